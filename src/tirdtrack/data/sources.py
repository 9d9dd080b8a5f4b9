"""Where training sequences come from: the datasets an experiment config lists.

Each :class:`~tirdtrack.config.schema.DatasetSpec` is a folder in any layout ``tirdtrack.io``
reads (a project dataset with ``list.txt``, or one sequence in the project, GOT-10k, LSOTB-TIR /
PTB-TIR, RGBT234 or DepthTrack layout). A spec with ``sim_suite`` names a cache folder that is
filled by the simulator the first time it is needed.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable
from pathlib import Path

from tirdtrack.config.schema import DatasetSpec
from tirdtrack.core.sequence import Sequence

__all__ = ["SimGenerator", "load_datasets", "open_dataset"]

log = logging.getLogger(__name__)

#: ``(spec, out_dir) -> None``: fills ``out_dir`` with a dataset (``list.txt`` + sequences).
SimGenerator = Callable[[DatasetSpec, Path], None]


def _has_dataset(path: Path) -> bool:
    return (path / "list.txt").is_file()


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
    if spec.sim_suite is not None and not _has_dataset(path):
        if generator is None:
            generator = _default_sim_generator()
        log.info("simulating the %r suite into %s (first use of this cache)", spec.sim_suite, path)
        path.mkdir(parents=True, exist_ok=True)
        generator(spec, path)
        if not _has_dataset(path):
            raise FileNotFoundError(f"{path}: the simulator wrote no list.txt")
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


def _default_sim_generator() -> SimGenerator:
    raise FileNotFoundError(
        "a sim_suite dataset cache is missing and this build has no simulator suite generator; "
        "run `tirdtrack simulate` into the folder first"
    )
