"""Where training sequences come from: the datasets an experiment config lists.

Each :class:`~tirdtrack.config.schema.DatasetSpec` is a folder in any layout ``tirdtrack.io``
reads (a project dataset with ``list.txt``, or one sequence in the project, GOT-10k, LSOTB-TIR /
PTB-TIR, RGBT234 or DepthTrack layout). A spec with ``sim_suite`` names a cache folder that is
filled by the simulator the first time it is needed. Such a cache records the simulator version
that filled it (``sim_version.txt``); a cache of another version is left alone and the suite is
simulated into a sibling folder ``<path>-simN`` instead, so old and new renderings never mix.
"""

from __future__ import annotations

import logging
import shutil
from collections.abc import Callable, Iterable
from pathlib import Path

from tirdtrack.config.schema import DatasetSpec
from tirdtrack.core.sequence import Sequence

__all__ = ["SimGenerator", "load_datasets", "open_dataset", "sim_cache_path", "simulate_cache"]

log = logging.getLogger(__name__)

#: ``(spec, out_dir) -> None``: fills ``out_dir`` with a dataset (``list.txt`` + sequences).
SimGenerator = Callable[[DatasetSpec, Path], None]


SIM_VERSION_FILE = "sim_version.txt"


def _has_dataset(path: Path) -> bool:
    return (path / "list.txt").is_file()


def _cache_version(path: Path) -> int | None:
    """The simulator version a cache folder records (1 when it predates the record)."""
    f = path / SIM_VERSION_FILE
    if f.is_file():
        try:
            return int(f.read_text().strip())
        except ValueError as e:
            raise ValueError(f"{f}: not a simulator version number") from e
    return 1 if _has_dataset(path) else None


def sim_cache_path(path: Path) -> Path:
    """Where the current simulator's suite for ``path`` lives (``path`` unless it is stale)."""
    from tirdtrack.sim import SIM_VERSION

    v = _cache_version(path)
    if v is None or v == SIM_VERSION:
        return path
    return path.with_name(f"{path.name}-sim{SIM_VERSION}")


def open_dataset(
    spec: DatasetSpec, base_dir: Path | None = None, generator: SimGenerator | None = None
) -> list[Sequence]:
    """The sequences of one dataset spec, generating a simulator cache first when asked.

    Args:
        spec: the dataset entry of the config.
        base_dir: folder relative paths resolve against (default: the working directory).
        generator: how to simulate a missing ``sim_suite`` cache (default:
            ``tirdtrack.sim``'s suite generator; tests pass a small one).

    Raises:
        FileNotFoundError: the folder does not exist and no simulator suite is configured.
    """
    from tirdtrack.io import open_path

    path = Path(spec.path)
    if base_dir is not None and not path.is_absolute():
        path = base_dir / path
    if spec.sim_suite is not None:
        stale = sim_cache_path(path)
        if stale != path:
            log.warning(
                "%s was simulated by another simulator version (%s); using %s",
                path,
                _cache_version(path),
                stale,
            )
            path = stale
    if spec.sim_suite is not None and not _has_dataset(path):
        if generator is None:
            generator = _default_sim_generator()
        log.info("simulating the %r suite into %s (first use of this cache)", spec.sim_suite, path)
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.is_dir() and any(path.iterdir()):
            raise FileNotFoundError(
                f"{path}: not empty but has no list.txt; remove it to let the simulator refill it"
            )
        generator(spec, path)
        if not _has_dataset(path):
            raise FileNotFoundError(f"{path}: the simulator wrote no list.txt")
        from tirdtrack.sim import SIM_VERSION

        tmp = path / (SIM_VERSION_FILE + ".partial")
        tmp.write_text(f"{SIM_VERSION}\n")
        tmp.replace(path / SIM_VERSION_FILE)
    if not path.exists():
        raise FileNotFoundError(f"dataset {spec.path}: folder not found ({path})")
    return open_path(path)


def load_datasets(
    specs: Iterable[DatasetSpec],
    modalities: tuple[str, ...],
    base_dir: Path | None = None,
    generator: SimGenerator | None = None,
) -> tuple[list[list[Sequence]], list[float]]:
    """Open every dataset; keep the sequences that carry all ``modalities``.

    Returns:
        ``(datasets, weights)``: per spec its usable sequences, and its weight.

    Raises:
        ValueError: no spec given, or a dataset has no sequence with all the modalities (the
            message names the dataset and what its sequences have).
    """
    datasets: list[list[Sequence]] = []
    weights: list[float] = []
    specs = list(specs)
    if not specs:
        raise ValueError("no datasets configured (data.train / data.val is empty)")
    for spec in specs:
        seqs = open_dataset(spec, base_dir, generator)
        usable = [s for s in seqs if all(s.has(m) for m in modalities)]
        if len(usable) < len(seqs):
            log.warning(
                "dataset %s: %d of %d sequences lack one of %s and are skipped",
                spec.path,
                len(seqs) - len(usable),
                len(seqs),
                list(modalities),
            )
        if not usable:
            have = sorted({m for s in seqs for m in s.modalities})
            raise ValueError(
                f"dataset {spec.path}: no sequence has all of {list(modalities)} (found {have})"
            )
        datasets.append(usable)
        weights.append(spec.weight)
    return datasets, weights


def simulate_cache(spec: DatasetSpec, out_dir: Path) -> None:
    """Fill ``out_dir`` with the simulator suite ``spec`` names, with a progress bar.

    Sequences are written into ``<out_dir>.partial`` and the folder is renamed into place when
    the suite is complete, so an interrupted run never leaves a half cache that looks whole (a
    stale ``.partial`` folder is discarded and regenerated).
    """
    from tqdm import tqdm

    from tirdtrack.io.dataset import write_dataset_list
    from tirdtrack.sim.parallel import available_workers
    from tirdtrack.sim.scenarios import suite_plan
    from tirdtrack.sim.writer import simulate_sequence

    if spec.sim_suite is None:
        raise ValueError(f"dataset {spec.path}: no sim_suite to simulate")
    out_dir = Path(out_dir)
    partial = out_dir.with_name(out_dir.name + ".partial")
    if partial.exists():
        shutil.rmtree(partial)
    partial.mkdir(parents=True)
    plan = suite_plan(spec.sim_suite, spec.sim_seed, spec.sim_sequences)
    names = []
    for name, scenario, seq_seed in tqdm(plan, desc=f"simulate {spec.sim_suite}", unit="seq"):
        simulate_sequence(
            partial / name,
            scenario,
            seq_seed,
            spec.sim_frames,
            rgb=spec.sim_rgb,
            tir=spec.sim_tir,
            name=name,
            extra_tags=(spec.sim_suite,),
            workers=available_workers(),
        )
        names.append(name)
    write_dataset_list(partial, names)
    if out_dir.exists():
        out_dir.rmdir()  # empty: open_dataset only simulates when no list.txt is there
    partial.rename(out_dir)


def _default_sim_generator() -> SimGenerator:
    return simulate_cache
