"""What a training run shows and records: the progress bar, TensorBoard scalars and image
panels, validation scores appended to RUN/metrics.jsonl. Only the main process has one."""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from slotlifter_node.data.datasets import SceneRayDataset
from slotlifter_node.training.evaluate import MetricSummary, score_scene, summarise
from slotlifter_node.training.schedules import StepSchedule
from slotlifter_node.training.visualize import panel


@dataclass(frozen=True)
class StepLosses:
    """Scalars of one optimiser step, averaged over ranks."""

    total: float
    colour: float
    depth: float | None
    guidance: float | None
    psnr: float
    grad_norm: float


class RunMonitor:
    def __init__(self, run_dir: Path, start_step: int, max_steps: int, val_data: SceneRayDataset | None, val_scenes: int, log_every: int) -> None:
        from torch.utils.tensorboard import SummaryWriter

        self.writer = SummaryWriter(str(run_dir / "tensorboard"))
        self.metrics_path = run_dir / "metrics.jsonl"
        self.val_data = val_data
        self.val_scenes = min(val_scenes, len(val_data)) if val_data is not None else 0
        self.log_every = log_every
        self.progress = tqdm(total=max_steps, initial=start_step, desc="train", unit="step", dynamic_ncols=True, mininterval=1.0)
        self.started = time.monotonic()
        self.recent: list[StepLosses] = []

    def after_step(self, step: int, losses: StepLosses, schedule: StepSchedule) -> None:
        self.recent = (self.recent + [losses])[-self.log_every :]
        self.progress.update(1)
        extra = {} if losses.guidance is None else {"guide": f"{losses.guidance:.3f}"}
        self.progress.set_postfix(loss=f"{losses.total:.4f}", psnr=f"{losses.psnr:.2f}", **extra, refresh=False)
        if step % self.log_every == 0:
            for name, value in dataclasses.asdict(losses).items():
                if value is not None:
                    self.writer.add_scalar(f"train/{name}", value, step)
            self.writer.add_scalar("schedule/lr", schedule.lr, step)
            self.writer.add_scalar("schedule/slot_noise", schedule.slot_noise, step)
            self.writer.add_scalar("schedule/lift_keep_ratio", schedule.lift_keep_ratio, step)
            self.writer.add_scalar("schedule/locality_on", float(schedule.background_box is not None), step)

    @torch.no_grad()
    def validate(self, model: torch.nn.Module, step: int) -> MetricSummary | None:
        """Score the first `val_scenes` val scenes (one source and one novel view each), log
        the scores and the first scene's panels. The caller's RNG state is left untouched, so
        validating never changes what training does next."""
        if not self.val_scenes:
            return None
        was_training = model.training
        model.eval()
        with torch.random.fork_rng(devices=[]):
            results = [score_scene(model, self.val_data.full_scene(i), self.val_data.near, self.val_data.far, views_per_role=1) for i in range(self.val_scenes)]
        model.train(was_training)
        summary = summarise([scores for scores, _ in results])
        for name, value in dataclasses.asdict(summary).items():
            if value is not None:
                self.writer.add_scalar(f"val/{name}", value, step)
        for view, prediction in results[0][1]:
            gt = view.target.rgb.numpy().reshape(view.height, view.width, 3)
            image = panel(gt, prediction.rgb, prediction.depth, prediction.segmentation, self.val_data.near, self.val_data.far)
            self.writer.add_image(f"val/{view.role}", image, step, dataformats="HWC")
        self._append_metrics(step, summary)
        self.progress.write(f"step {step}: val " + ", ".join(f"{k} {v:.4f}" for k, v in dataclasses.asdict(summary).items() if v is not None))
        return summary

    def _append_metrics(self, step: int, summary: MetricSummary) -> None:
        row = {
            "step": step,
            "wall_time_s": round(time.monotonic() - self.started, 1),  # since this process started
            "unix_time": round(time.time(), 1),  # comparable across resumed segments of a run
            "split": "val",
            "train_loss": float(np.mean([l.total for l in self.recent])) if self.recent else None,
            "train_psnr": float(np.mean([l.psnr for l in self.recent])) if self.recent else None,
            **dataclasses.asdict(summary),
        }
        with self.metrics_path.open("a") as file:
            file.write(json.dumps(row) + "\n")

    def close(self) -> None:
        self.progress.close()
        self.writer.close()
