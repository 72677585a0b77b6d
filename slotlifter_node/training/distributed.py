"""Training on several processes, GPUs or machines with PyTorch's own engine (DDP).

Launch with torchrun, which sets RANK / WORLD_SIZE / LOCAL_RANK and the rendezvous:

    torchrun --nproc_per_node 2 -m slotlifter_node.training --preset P --data D --out R
    torchrun --nnodes 2 --node_rank 0 --rdzv_backend c10d --rdzv_endpoint HOST:29500 \
        --nproc_per_node 8 -m slotlifter_node.training ...      (the same on every node)

Without those variables everything runs in one process and nothing here talks to anyone.
gloo is the backend on CPU, nccl on CUDA.

Data order: `StepBatchSampler` plays the role of `torch.utils.data.DistributedSampler` (each
rank takes a disjoint share of every global batch of a per-epoch shuffle), but indexes the
stream by optimiser step, so a run resumed at step s reads exactly the batches an
uninterrupted run would have read from step s on.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import torch
import torch.distributed as dist
from torch.utils.data import Sampler


@dataclass(frozen=True)
class DistributedContext:
    """Where this process sits: rank 0 of world size 1 when not launched by torchrun."""

    rank: int
    world_size: int
    device: torch.device

    @property
    def is_main(self) -> bool:
        """Only the main process logs, evaluates and writes checkpoints."""
        return self.rank == 0

    @property
    def is_distributed(self) -> bool:
        return self.world_size > 1


def init_distributed(device: str) -> DistributedContext:
    """Join the process group torchrun set up (if any) and pick this process's device.

    device: "cpu" or "cuda"; with CUDA each process takes the GPU of its LOCAL_RANK.
    """
    if device == "cuda" and not torch.cuda.is_available():
        raise RuntimeError("--device cuda asked for, but torch sees no CUDA device")
    world_size = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    chosen = torch.device("cuda", local_rank) if device == "cuda" else torch.device("cpu")
    if device == "cuda":
        torch.cuda.set_device(chosen)
    if world_size > 1 and not dist.is_initialized():
        dist.init_process_group(backend="nccl" if device == "cuda" else "gloo")
    return DistributedContext(rank=rank, world_size=world_size, device=chosen)


def shutdown_distributed() -> None:
    if dist.is_initialized():
        dist.destroy_process_group()


def any_rank(flag: bool, context: DistributedContext) -> bool:
    """True when `flag` is set on any rank, so that every rank stops at the same step (a rank
    that stopped alone would leave the others waiting in the gradient all-reduce forever)."""
    if not context.is_distributed:
        return flag
    value = torch.tensor([float(flag)], device=context.device)
    dist.all_reduce(value, op=dist.ReduceOp.MAX)
    return bool(value.item())


def mean_over_ranks(value: float, context: DistributedContext) -> float:
    """The mean of a scalar over all ranks (for logging the global-batch loss)."""
    if not context.is_distributed:
        return value
    tensor = torch.tensor([value], device=context.device, dtype=torch.float64 if context.device.type == "cpu" else torch.float32)
    dist.all_reduce(tensor, op=dist.ReduceOp.SUM)
    return tensor.item() / context.world_size


class StepBatchSampler(Sampler):
    """Yields, for each optimiser step from `start_step` to `max_steps`, this rank's share of the
    global batch as (scene index, draw id) pairs.

    The global stream of draws 0, 1, 2, ... visits the scenes in a fresh permutation per epoch
    (seeded by `seed` and the epoch); step t owns draws t*G .. t*G + G - 1 (G = global batch)
    and rank r takes the r-th contiguous slice of them. The draw id also seeds the rays a
    sample draws, so the whole input of a step is a function of (seed, step, rank).
    """

    def __init__(self, num_scenes: int, scenes_per_rank: int, *, rank: int, world_size: int, seed: int, start_step: int, max_steps: int) -> None:
        if num_scenes <= 0:
            raise ValueError("StepBatchSampler: the data set has no scenes")
        self.num_scenes = num_scenes
        self.scenes_per_rank = scenes_per_rank
        self.rank = rank
        self.world_size = world_size
        self.seed = seed
        self.start_step = start_step
        self.max_steps = max_steps
        self._permutations: dict[int, np.ndarray] = {}

    def __len__(self) -> int:
        return max(0, self.max_steps - self.start_step)

    def __iter__(self):
        global_batch = self.scenes_per_rank * self.world_size
        for step in range(self.start_step, self.max_steps):
            first = step * global_batch + self.rank * self.scenes_per_rank
            yield [(self._scene_of(draw), draw) for draw in range(first, first + self.scenes_per_rank)]

    def _scene_of(self, draw: int) -> int:
        epoch, position = divmod(draw, self.num_scenes)
        if epoch not in self._permutations:
            self._permutations = {epoch: np.random.default_rng([self.seed, epoch]).permutation(self.num_scenes)}
        return int(self._permutations[epoch][position])
