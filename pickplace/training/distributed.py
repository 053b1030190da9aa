"""Several processes, one training: `torchrun --nproc_per_node=N -m pickplace.train task=detect`.

torchrun starts N copies of the command and tells each its RANK, WORLD_SIZE and LOCAL_RANK. Each
copy draws its own crops (its seed plus its rank), DDP averages the gradients, and so every copy
takes the same step and ends with the same weights; only rank 0 validates, logs and saves. Each
rank's batch is `optim.batch`: N processes see N times the crops per step (DDP's usual scaling).
NCCL joins GPUs; gloo joins CPU processes (what the test runs, two on one machine).
"""

from __future__ import annotations

import hashlib
import os

import torch
import torch.distributed as dist
from torch import nn


def ranks() -> tuple[int, int, int]:
    """(rank, world size, local rank) as torchrun sets them; (0, 1, 0) for a plain run."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return 0, 1, 0
    return int(os.environ["RANK"]), world, int(os.environ.get("LOCAL_RANK", "0"))


def start(dev: torch.device) -> torch.device:
    """Join the process group (NCCL on CUDA, gloo on the CPU); the device of this rank."""
    rank, world, local = ranks()
    if dev.type == "cuda":
        dev = torch.device("cuda", local)  # one GPU per process, as torchrun's nproc_per_node
        torch.cuda.set_device(dev)
    if not dist.is_initialized():
        dist.init_process_group("nccl" if dev.type == "cuda" else "gloo", rank=rank,
                                world_size=world)
    return dev


def wrap(net: nn.Module, dev: torch.device) -> nn.Module:
    """DDP over `net` (it broadcasts rank 0's initial weights, then averages every gradient)."""
    import warnings

    from torch.nn.parallel import DistributedDataParallel

    # The depthwise convolutions' gradients come in another memory layout than DDP's buckets: a
    # copy per step, harmless at heatnet's size; the warning would repeat on every rank.
    warnings.filterwarnings("ignore", message="Grad strides do not match bucket view strides")
    return DistributedDataParallel(net, device_ids=[dev.index] if dev.type == "cuda" else None)


def sync_buffers(net: nn.Module) -> None:
    """Rank 0's BatchNorm statistics to every rank: DDP keeps the weights equal, but each rank's
    last forward pass moved its own running statistics."""
    for b in net.buffers():
        dist.broadcast(b, 0)


def from_rank0(value: object) -> object:
    """Rank 0's `value` on every rank (e.g. whether its run folder already holds this run)."""
    box = [value]
    dist.broadcast_object_list(box, 0)
    return box[0]


def finish() -> None:
    """Wait for every rank (rank 0 saves first), then leave the group."""
    if dist.is_initialized():
        dist.barrier()
        dist.destroy_process_group()


def digest(net: nn.Module) -> str:
    """A short fingerprint of every weight and buffer: equal on every rank after training."""
    h = hashlib.sha256()
    for k, v in sorted(net.state_dict().items()):
        h.update(k.encode())
        h.update(v.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()[:16]
