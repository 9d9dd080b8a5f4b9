"""Two-process DDP over gloo on the CPU: the same code path torchrun uses on GPUs."""

from __future__ import annotations

import os
import shutil
import socket
from pathlib import Path

import pytest
import torch
import torch.multiprocessing as mp

from tirdtrack.config import load_config
from tirdtrack.models.checkpoint import read_checkpoint
from tirdtrack.train import train

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "train"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _worker(rank: int, world: int, port: int, overrides: list[str], tmp: str, gen) -> None:  # type: ignore[no-untyped-def]
    os.environ.update(
        MASTER_ADDR="127.0.0.1",
        MASTER_PORT=str(port),
        RANK=str(rank),
        WORLD_SIZE=str(world),
        LOCAL_RANK=str(rank),
    )
    torch.set_num_threads(1)
    cfg = load_config(CONFIGS / "tird_fast.yaml", overrides)
    res = train(cfg, out=Path(tmp) / "runs", base_dir=Path(tmp), sim_generator=gen)
    # each rank saves its own weights: DDP must have kept them identical
    torch.save(res.model.state_dict(), Path(tmp) / f"rank{rank}.pt")
    torch.distributed.destroy_process_group()


@pytest.mark.slow
def test_two_process_gloo(tmp_path: Path, tiny, sim_generator) -> None:  # type: ignore[no-untyped-def]
    over = [
        *tiny,
        "train.epochs=2",
        "train.batch_size=1",
        "train.samples_per_epoch=4",
        "train.checkpoint_every=1",
        "train.val_samples=3",  # uneven validation shards (2 + 1 batches) must not deadlock
        "train.val_ao_sequences=3",
    ]
    # the free port can be taken by another job between choosing and binding it (CI shares the
    # machine); only such rendezvous failures are retried, with a fresh port and folder
    for attempt in range(3):
        try:
            mp.spawn(
                _worker,
                args=(2, _free_port(), over, str(tmp_path), sim_generator),
                nprocs=2,
                join=True,
            )
            break
        except mp.ProcessRaisedException as exc:
            network = ("Address already in use", "EADDRINUSE", "Connection", "timed out")
            if attempt == 2 or not any(k in str(exc) for k in network):
                raise
            shutil.rmtree(tmp_path / "runs", ignore_errors=True)
    run = tmp_path / "runs" / "tird_fast-001"
    assert not (tmp_path / "runs" / "tird_fast-002").exists()  # one shared run directory
    ckpt = read_checkpoint(run / "final.pt")
    extra = ckpt["extra"]
    assert extra["world_size"] == 2 and extra["epoch"] == 2
    assert extra["iteration"] == 4  # 4 samples / (1 per process x 2 processes) x 2 epochs
    lines = (run / "metrics.jsonl").read_text().splitlines()
    assert len(lines) == 2 and "val/iou" in lines[-1]
    r0 = torch.load(tmp_path / "rank0.pt", weights_only=True)
    r1 = torch.load(tmp_path / "rank1.pt", weights_only=True)
    params = {
        n for n, _ in ckpt["model_state"].items() if "running" not in n and "num_batches" not in n
    }
    for k in params:
        torch.testing.assert_close(r0[k], r1[k], rtol=0, atol=0, msg=k)
        torch.testing.assert_close(ckpt["model_state"][k], r0[k], rtol=0, atol=0, msg=k)


def _torchrun_worker(rank: int, world: int, port: int, cfg_path: str, over: list[str], out: str):  # type: ignore[no-untyped-def]
    os.environ.update(
        MASTER_ADDR="127.0.0.1",
        MASTER_PORT=str(port),
        RANK=str(rank),
        WORLD_SIZE=str(world),
        LOCAL_RANK=str(rank),
    )
    torch.set_num_threads(1)
    train(load_config(Path(cfg_path), over), out=Path(out))
    torch.distributed.destroy_process_group()


@pytest.mark.slow
def test_torchrun_command_of_the_docs(tmp_path: Path, tiny, sim_generator) -> None:  # type: ignore[no-untyped-def]
    """The documented ``torchrun`` launch trains the same weights as two spawned processes."""
    import subprocess
    import sys

    from tirdtrack.config.schema import DatasetSpec

    data = {}
    for suite in ("train", "val"):
        data[suite] = tmp_path / "cache" / suite
        data[suite].mkdir(parents=True)
        sim_generator(DatasetSpec(path=str(data[suite]), sim_suite=suite), data[suite])
    cfg_path = tmp_path / "exp.yaml"
    cfg_path.write_text(
        f"_base_: {CONFIGS / 'tird_fast.yaml'}\n"
        f"data:\n  train: [{{path: {data['train']}}}]\n  val: [{{path: {data['val']}}}]\n"
    )
    over = [*tiny, "train.epochs=2", "train.batch_size=1", "train.samples_per_epoch=4"]
    for attempt in range(3):
        try:
            mp.spawn(
                _torchrun_worker,
                args=(2, _free_port(), str(cfg_path), over, str(tmp_path / "spawned")),
                nprocs=2,
                join=True,
            )
            break
        except mp.ProcessRaisedException as exc:
            network = ("Address already in use", "EADDRINUSE", "Connection", "timed out")
            if attempt == 2 or not any(k in str(exc) for k in network):
                raise
            shutil.rmtree(tmp_path / "spawned", ignore_errors=True)
    torchrun = Path(sys.executable).with_name("torchrun")
    if not torchrun.is_file():
        pytest.skip(f"no torchrun beside {sys.executable}")
    src = Path(__file__).resolve().parents[2] / "src"
    env = {
        **os.environ,
        "OMP_NUM_THREADS": "1",
        "PYTHONPATH": os.pathsep.join([str(src), os.environ.get("PYTHONPATH", "")]),
    }
    # docs/training.md: torchrun --standalone --nproc-per-node N -m tirdtrack.cli.main train ...
    cmd = [str(torchrun), "--standalone", "--nproc-per-node", "2", "-m", "tirdtrack.cli.main"]
    cmd += ["train", str(cfg_path), *(a for o in over for a in ("--set", o))]
    cmd += ["--out", str(tmp_path / "torchrun")]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    a = read_checkpoint(tmp_path / "spawned" / "tird_fast-001" / "final.pt")
    b = read_checkpoint(tmp_path / "torchrun" / "tird_fast-001" / "final.pt")
    assert b["extra"]["world_size"] == 2 and b["extra"]["iteration"] == 4
    for k, v in a["model_state"].items():
        torch.testing.assert_close(b["model_state"][k], v, rtol=0, atol=0, msg=k)
