"""DDP on gloo: two CPU processes give the same update as one process on the same global
batch; the step sampler splits global batches between ranks and resumes mid-stream."""

import multiprocessing
from pathlib import Path

import pytest
import torch

from slotlifter_node.config import DataConfig
from slotlifter_node.data.datasets import FormatScenes, SceneRayDataset, make_collate
from slotlifter_node.model.presets import load_preset
from slotlifter_node.model.slotlifter import SlotLifter
from slotlifter_node.training.distributed import StepBatchSampler
from slotlifter_node.training.optim import build_optimizer
from slotlifter_node.training.schedules import StepSchedule
from slotlifter_node.training.trainer import _RenderStep, training_loss
from slotlifter_sim.config import GenerateConfig
from slotlifter_sim.generate import generate_dataset
from tiny_model import TINY_MODEL

TINY = {"model": TINY_MODEL}
DATA = DataConfig(image_size=(32, 32), num_source_views=4, near=0.5, far=5.0)
LR = 1e-3
# deterministic forward: no slot noise, every ray lifted; eval mode turns off jitter and drop-path
SCHEDULE = StepSchedule(lr=LR, slot_noise=0.0, lift_keep_ratio=1.0, background_box=1.0)


def _global_batch(data_dir: Path, indices: list[int]):
    dataset = SceneRayDataset(FormatScenes(data_dir, "train"), DATA, ray_batch=24)
    return make_collate(DATA.near, DATA.far)([dataset[(i, i)] for i in indices])


def _one_step(module, model, batch) -> tuple[dict, dict]:
    """(gradients, parameters after one Lion step)."""
    optimizer = build_optimizer(model.parameters(), LR, 1e-3)
    loss, _, _ = training_loss(module(batch, SCHEDULE)[0], batch, 0.0)
    loss.backward()
    grads = {name: p.grad.clone() for name, p in model.named_parameters()}
    optimizer.step()
    return grads, {name: p.detach().clone() for name, p in model.named_parameters()}


def _tiny_model():
    torch.manual_seed(0)
    return SlotLifter(load_preset("tabletop-small", TINY).model).eval()


def _rank_worker(rank: int, world_size: int, store: str, data_dir: str, result: str) -> None:
    import torch.distributed as dist
    from torch.nn.parallel import DistributedDataParallel

    torch.set_num_threads(1)
    dist.init_process_group("gloo", init_method=f"file://{store}", rank=rank, world_size=world_size)
    model = _tiny_model()
    module = DistributedDataParallel(_RenderStep(model))
    grads, params = _one_step(module, model, _global_batch(Path(data_dir), [rank]))
    if rank == 0:
        torch.save({"grads": grads, "params": params}, result)
    dist.destroy_process_group()


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("data")
    generate_dataset(GenerateConfig(rig_path="calibration/rigs/sim-tabletop-4cam.yaml", scenes=4, size=32, novel_views=1, workers=1, val_scenes=1, test_scenes=1), out, progress=False)
    return out


@pytest.mark.slow  # starts two python processes
def test_two_gloo_processes_match_one_process_on_the_global_batch(data_dir, tmp_path):
    context = multiprocessing.get_context("spawn")
    result = tmp_path / "ddp.pt"
    workers = [context.Process(target=_rank_worker, args=(rank, 2, str(tmp_path / "store"), str(data_dir), str(result))) for rank in range(2)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join(timeout=240)
        assert worker.exitcode == 0
    distributed = torch.load(result, weights_only=True)

    model = _tiny_model()
    grads, params = _one_step(_RenderStep(model), model, _global_batch(data_dir, [0, 1]))
    for name, grad in grads.items():
        # float sums run in another order across processes; a wrong reduction (sum, not mean) is off by 2x
        assert torch.allclose(distributed["grads"][name], grad, rtol=1e-3, atol=1e-6), name
    # Lion steps by the gradient's sign, which rounding may flip only where the gradient is ~0
    clear = {name: grad.abs() > 1e-5 for name, grad in grads.items()}
    assert sum(int(m.sum()) for m in clear.values()) > 0.9 * sum(m.numel() for m in clear.values())
    for name, p in params.items():
        assert torch.allclose(distributed["params"][name][clear[name]], p[clear[name]], atol=1e-7), name


def test_step_sampler_splits_global_batches_and_resumes():
    single = list(StepBatchSampler(5, 4, rank=0, world_size=1, seed=3, start_step=0, max_steps=6))
    ranks = [list(StepBatchSampler(5, 2, rank=r, world_size=2, seed=3, start_step=0, max_steps=6)) for r in range(2)]
    assert [a + b for a, b in zip(*ranks)] == single
    assert list(StepBatchSampler(5, 4, rank=0, world_size=1, seed=3, start_step=4, max_steps=6)) == single[4:]
    # every scene once per epoch of 5 draws
    draws = [pair for step in single for pair in step]
    assert sorted(scene for scene, _ in draws[:5]) == list(range(5))
    assert [draw for _, draw in draws] == list(range(24))
