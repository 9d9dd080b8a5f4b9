"""Config loader: _base_ inheritance, typed --set overrides, unknown keys, round trips.

Uses a small local schema so these tests do not depend on the models package's ``ModelConfig``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import pytest

from tirdtrack.config import (
    ConfigError,
    config_from_dict,
    config_to_dict,
    dump_config,
    load_config,
    parse_override,
)


class Colour(enum.Enum):
    RED = "red"
    BLUE = "blue"


@dataclass(frozen=True)
class Inner:
    size: int = 8
    factor: float = 2.0
    name: str = "x"


@dataclass(frozen=True)
class Item:
    path: str = "p"
    weight: float = 1.0


@dataclass(frozen=True)
class Root:
    inner: Inner = field(default_factory=Inner)
    lr: float = 1e-4
    flag: bool = False
    mode: Literal["box", "score"] = "box"
    colour: Colour = Colour.RED
    sizes: tuple[int, ...] = (1, 2)
    pair: tuple[float, float] = (0.9, 0.999)
    maybe: int | None = None
    items: tuple[Item, ...] = ()
    tags: dict[str, float] = field(default_factory=dict)


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def test_defaults_from_empty_file(tmp_path: Path) -> None:
    cfg = load_config(_write(tmp_path / "a.yaml", ""), schema=Root)
    assert cfg == Root()


def test_base_chain_deep_merge_relative_paths(tmp_path: Path) -> None:
    _write(tmp_path / "models" / "m.yaml", "inner: {size: 16, name: base}\nlr: 3.0e-4\n")
    _write(tmp_path / "common.yaml", "flag: true\ninner: {factor: 5}\n")
    top = _write(
        tmp_path / "exp" / "e.yaml",
        "_base_: [../models/m.yaml, ../common.yaml]\ninner: {name: top}\nsizes: [4]\n",
    )
    cfg = load_config(top, schema=Root)
    # deep merge: size from m, factor from common, name from the top file; lists replace
    assert cfg.inner == Inner(size=16, factor=5.0, name="top")
    assert cfg.lr == pytest.approx(3e-4)
    assert cfg.flag is True
    assert cfg.sizes == (4,)


def test_base_as_single_string_and_later_base_wins(tmp_path: Path) -> None:
    _write(tmp_path / "a.yaml", "lr: 1.0\n")
    _write(tmp_path / "b.yaml", "_base_: a.yaml\nlr: 2.0\n")
    top = _write(tmp_path / "c.yaml", "_base_: [b.yaml, a.yaml]\n")
    assert load_config(top, schema=Root).lr == 1.0
    top2 = _write(tmp_path / "d.yaml", "_base_: [a.yaml, b.yaml]\n")
    assert load_config(top2, schema=Root).lr == 2.0


def test_overrides_are_coerced_by_annotation(tmp_path: Path) -> None:
    top = _write(tmp_path / "e.yaml", "inner: {size: 16}\n")
    cfg = load_config(
        top,
        [
            "lr=3e-4",  # YAML 1.1 reads this as a string; the float annotation fixes it
            "inner.size=32",
            "inner.name=123",  # a str field keeps the raw text
            "flag=yes",
            "mode=score",
            "colour=blue",
            "sizes=[3, 4, 5]",
            "pair=[0.5, 0.6]",
            "maybe=7",
            "items=[{path: a, weight: 2}]",
            "tags={a: 1}",
        ],
        schema=Root,
    )
    assert cfg.lr == pytest.approx(3e-4) and isinstance(cfg.lr, float)
    assert cfg.inner.size == 32 and cfg.inner.name == "123"
    assert cfg.flag is True
    assert cfg.mode == "score"
    assert cfg.colour is Colour.BLUE
    assert cfg.sizes == (3, 4, 5)
    assert cfg.pair == (0.5, 0.6)
    assert cfg.maybe == 7
    assert cfg.items == (Item("a", 2.0),)
    assert cfg.tags == {"a": 1.0}
    assert load_config(top, ["maybe=none"], schema=Root).maybe is None


def test_unknown_key_in_base_names_that_file_and_nearest(tmp_path: Path) -> None:
    base = _write(tmp_path / "base.yaml", "inner: {sise: 3}\n")
    top = _write(tmp_path / "top.yaml", "_base_: base.yaml\n")
    with pytest.raises(ConfigError) as err:
        load_config(top, schema=Root)
    msg = str(err.value)
    assert str(base) in msg and "'sise'" in msg and "'size'" in msg


def test_unknown_override_key_suggests(tmp_path: Path) -> None:
    top = _write(tmp_path / "top.yaml", "")
    with pytest.raises(ConfigError, match=r"--set 'inner.facter=3'.*did you mean 'factor'"):
        load_config(top, ["inner.facter=3"], schema=Root)
    with pytest.raises(ConfigError, match="is a value, not a section"):
        load_config(top, ["lr.x=3"], schema=Root)


def test_bad_values_name_the_source(tmp_path: Path) -> None:
    top = _write(tmp_path / "top.yaml", "inner: {size: big}\n")
    with pytest.raises(ConfigError, match=r"top\.yaml.*inner\.size.*expected an int"):
        load_config(top, schema=Root)
    ok = _write(tmp_path / "ok.yaml", "")
    with pytest.raises(ConfigError, match=r"--set 'mode=boxx'.*not one of"):
        load_config(ok, ["mode=boxx"], schema=Root)
    with pytest.raises(ConfigError, match="expected 2 items"):
        load_config(ok, ["pair=[1, 2, 3]"], schema=Root)
    with pytest.raises(ConfigError, match="expected a bool"):
        load_config(ok, ["flag=maybe"], schema=Root)
    with pytest.raises(ConfigError, match=r"expected KEY\.PATH=VALUE"):
        parse_override("lr")


def test_invalid_yaml_and_missing_base(tmp_path: Path) -> None:
    bad = _write(tmp_path / "bad.yaml", "a: [1, 2\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml.*line"):
        load_config(bad, schema=Root)
    top = _write(tmp_path / "top.yaml", "_base_: nothere.yaml\n")
    with pytest.raises(FileNotFoundError, match=r"top\.yaml.*nothere\.yaml"):
        load_config(top, schema=Root)
    with pytest.raises(FileNotFoundError):
        load_config(tmp_path / "absent.yaml", schema=Root)


def test_base_cycle_is_reported(tmp_path: Path) -> None:
    _write(tmp_path / "a.yaml", "_base_: b.yaml\n")
    _write(tmp_path / "b.yaml", "_base_: a.yaml\n")
    with pytest.raises(ConfigError, match="cycle"):
        load_config(tmp_path / "a.yaml", schema=Root)


def test_dump_round_trip(tmp_path: Path) -> None:
    cfg = Root(
        inner=Inner(3, 1.5, "n"),
        lr=2e-5,
        flag=True,
        mode="score",
        colour=Colour.BLUE,
        sizes=(9,),
        maybe=4,
        items=(Item("q", 0.5), Item("r", 3.0)),
        tags={"k": 2.0},
    )
    text = dump_config(cfg)
    back = load_config(_write(tmp_path / "dump.yaml", text), schema=Root)
    assert back == cfg
    assert config_from_dict(Root, config_to_dict(cfg)) == cfg


def test_untyped_values_read_as_yaml_with_a_float_fallback() -> None:
    from tirdtrack.config import parse_option, parse_scalar

    assert parse_scalar("25") == 25 and isinstance(parse_scalar("25"), int)
    # YAML 1.1 leaves 1e-3 a string; the command line means the float
    assert parse_scalar("1e-3") == 0.001 and parse_scalar("2.5") == 2.5
    assert parse_scalar("false") is False and parse_scalar("null") is None
    assert parse_scalar("otsu") == "otsu" and parse_scalar("[1, 2]") == [1, 2]
    assert parse_option(" update_interval = 7") == ("update_interval", 7)
    with pytest.raises(ConfigError, match="expected KEY=VALUE"):
        parse_option("no-equals-sign")


def test_list_values_take_the_comma_form() -> None:
    from tirdtrack.config import coerce_value

    assert coerce_value("0.3,0.6", tuple[float, ...], "x") == (0.3, 0.6)
    assert coerce_value("[0.3, 0.6]", tuple[float, ...], "x") == (0.3, 0.6)
    assert coerce_value("0.5", tuple[float, ...], "x") == (0.5,)
    assert coerce_value("", tuple[float, ...], "x") == ()
    with pytest.raises(ConfigError, match=r"x\[1\]: expected a float, got 'b'"):
        coerce_value("0.3,b", tuple[float, ...], "x")


def test_merge_config_layers_lowest_first() -> None:
    from tirdtrack.config import TrackConfig, merge_config, resolve_track_config

    carried = {"lost_threshold": 0.1, "depth_window_m": 1.0}
    cfg = resolve_track_config(carried, {"lost_threshold": "0.2"}, None)
    assert cfg == TrackConfig(lost_threshold=0.2, depth_window_m=1.0)
    # a whole config replaces every lower layer (an experiment's resolved track section)
    assert merge_config(TrackConfig, carried, TrackConfig(update_interval=5)) == TrackConfig(
        update_interval=5
    )
    with pytest.raises(ConfigError, match="cli: unknown key 'windw'; did you mean 'window'"):
        resolve_track_config({"windw": True}, where="cli")
    with pytest.raises(ConfigError, match="rgb_source must be 'rgb' or 'tir'"):
        resolve_track_config({"rgb_source": "depth"})
