"""`slotlifter train` end to end on a tiny generated data set: a 20-step run, exact resume,
SIGINT checkpointing, then `slotlifter eval` (and through another rig)."""

import json
import re
import signal
import subprocess
import sys
import time
from dataclasses import asdict, replace
from functools import partial
from pathlib import Path

import pytest
import torch
import yaml

from slotlifter_node.perception.mask_refinement import MaskRefinement
from slotlifter_node.perception.surface_masks import SurfaceMasks
from slotlifter_node.training.evaluate import EvalOptions, evaluate, score_scene
from slotlifter_node.training import trainer
from slotlifter_node.training.distributed import DistributedContext
from slotlifter_node.training.trainer import DeadDensityError, TrainOptions, check_density, latest_checkpoint, train, training_loss
from slotlifter_node.types import RenderOutput
from slotlifter_sim.generate import rerender
from tiny_model import TINY_MODEL, generate_tiny_dataset

# tabletop-small with narrow widths and few rays, so 20 steps take seconds on a loaded CPU
TINY = {
    "model": TINY_MODEL,
    "data": {"image_size": [32, 32], "target_size": None},
    "train": {"ray_batch": 32, "warmup_steps": 5, "val_every": 10, "checkpoint_every": 10, "log_every": 5, "val_scenes": 1, "depth_loss_weight": 0.1},
}


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return generate_tiny_dataset(tmp_path_factory.mktemp("data"))


@pytest.fixture(scope="module")
def overrides(tmp_path_factory):
    path = tmp_path_factory.mktemp("config") / "tiny.yaml"
    path.write_text(yaml.safe_dump(TINY))
    return path


def _options(data_dir, overrides, out, **kwargs):
    return TrainOptions(preset="tabletop-small", data=data_dir, out=out, config=overrides, **kwargs)


def _weights(path):
    return torch.load(path, weights_only=True)["model"]


@pytest.fixture(scope="module")
def straight_run(data_dir, overrides, tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "straight"
    assert train(_options(data_dir, overrides, out, steps=20)) == 20
    return out


@pytest.mark.slow  # seconds unloaded; minutes on a busy 2-core machine
def test_smoke_run_writes_config_checkpoints_and_val_metrics(straight_run):
    assert latest_checkpoint(straight_run).name == "step_0000020.pt"
    assert (straight_run / "checkpoints" / "best.pt").is_file()
    saved = yaml.safe_load((straight_run / "config.yaml").read_text())
    assert saved["name"] == "tabletop-small" and saved["train"]["max_steps"] == 20
    rows = [json.loads(line) for line in (straight_run / "metrics.jsonl").read_text().splitlines()]
    assert [row["step"] for row in rows] == [10, 20]
    assert all(-1.0 <= row["fg_ari"] <= 1.0 and row["psnr"] > 0 and row["train_loss"] > 0 for row in rows)
    assert list((straight_run / "tensorboard").glob("events.out.tfevents.*"))


@pytest.mark.slow  # seconds unloaded; minutes on a busy 2-core machine
def test_resume_continues_exactly(straight_run, data_dir, overrides, tmp_path):
    out = tmp_path / "resumed"
    assert train(_options(data_dir, overrides, out, steps=13)) == 13
    assert train(_options(data_dir, overrides, out, steps=20, resume=True)) == 20
    straight, resumed = _weights(straight_run / "checkpoints" / "step_0000020.pt"), _weights(out / "checkpoints" / "step_0000020.pt")
    assert all(torch.equal(straight[name], resumed[name]) for name in straight)


@pytest.mark.slow  # seconds unloaded; minutes on a busy 2-core machine
def test_run_folder_is_never_overwritten_and_resume_needs_a_checkpoint(straight_run, data_dir, overrides, tmp_path):
    with pytest.raises(FileExistsError, match="--resume"):
        train(_options(data_dir, overrides, straight_run, steps=30))
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        train(_options(data_dir, overrides, tmp_path / "empty", resume=True))


@pytest.mark.slow  # seconds unloaded; minutes on a busy 2-core machine
def test_init_from_warm_starts_a_grown_model_and_only_a_new_run(straight_run, data_dir, tmp_path):
    grown = tmp_path / "grown.yaml"
    grown.write_text(yaml.safe_dump({**TINY, "model": {**TINY["model"], "encoder": {**TINY["model"]["encoder"], "input_skip": True}}}))
    start = straight_run / "checkpoints" / "step_0000020.pt"
    out = tmp_path / "warm"
    options = TrainOptions(preset="tabletop-small", data=data_dir, out=out, config=grown, steps=1, init_from=start)
    assert train(options) == 1
    before, after = _weights(start), _weights(latest_checkpoint(out))
    assert all(torch.equal(before[name], after[name]) for name in before)  # step 0's learning rate is 0: every weight as loaded
    assert set(after) - set(before) == {"encoder.input_skip.weight", "encoder.input_skip.bias"}
    with pytest.raises(ValueError, match="--init-from starts a new run"):
        train(replace(options, steps=5))


def test_check_density_counts_steps_that_render_nothing_and_resets_on_any_opacity(tmp_path):
    one_process = DistributedContext(rank=0, world_size=1, device=torch.device("cpu"))
    nothing, something = torch.zeros(2, 8), torch.zeros(2, 8).index_fill_(1, torch.tensor([3]), 1e-3)
    dead_steps = 0
    for step in range(1, trainer.DEAD_DENSITY_STEPS):
        dead_steps = check_density(nothing, dead_steps, step, tmp_path, one_process)
    assert dead_steps == trainer.DEAD_DENSITY_STEPS - 1
    assert check_density(something, dead_steps, trainer.DEAD_DENSITY_STEPS, tmp_path, one_process) == 0
    with pytest.raises(DeadDensityError, match=rf"{re.escape(str(tmp_path))}.*for {trainer.DEAD_DENSITY_STEPS} steps in a row \(steps 2-"):
        check_density(nothing, trainer.DEAD_DENSITY_STEPS - 1, trainer.DEAD_DENSITY_STEPS + 1, tmp_path, one_process)


@pytest.mark.slow  # seconds unloaded; minutes on a busy 2-core machine
def test_a_run_whose_density_died_stops_with_a_clear_error(straight_run, data_dir, overrides, tmp_path, monkeypatch):
    # exp(-1e4) is 0 in float32: every point's density and its gradient are zero, as in a run whose slot logits all went negative
    checkpoint = torch.load(straight_run / "checkpoints" / "step_0000020.pt", weights_only=True)
    checkpoint["model"]["decoder.log_density_scale"].fill_(-1e4)
    dead = tmp_path / "dead.pt"
    torch.save(checkpoint, dead)
    monkeypatch.setattr(trainer, "DEAD_DENSITY_STEPS", 3)
    with pytest.raises(DeadDensityError, match=r"for 3 steps in a row \(steps 1-3\)"):
        train(_options(data_dir, overrides, tmp_path / "run", steps=10, init_from=dead))


COLOUR_PATH = ["decoder.slot_to_point", "decoder.lifted_to_colour", "decoder.colour_mlp"]


@pytest.mark.slow  # seconds unloaded; minutes on a busy 2-core machine
def test_a_colour_path_fine_tune_leaves_every_other_weight_as_it_was(straight_run, data_dir, tmp_path):
    config = tmp_path / "colour.yaml"
    config.write_text(yaml.safe_dump({**TINY, "model": {**TINY["model"], "decoder": {**TINY["model"].get("decoder", {}), "lifted_colour": True}},
                                      "train": {**TINY["train"], "trainable": COLOUR_PATH, "warmup_steps": 0}}))
    start = straight_run / "checkpoints" / "step_0000020.pt"
    out = tmp_path / "colour"
    assert train(TrainOptions(preset="tabletop-small", data=data_dir, out=out, config=config, steps=3, init_from=start)) == 3
    before, after = _weights(start), _weights(latest_checkpoint(out))
    moved = {name for name in before if not torch.equal(before[name], after[name])}
    assert moved and all(name.startswith(tuple(COLOUR_PATH)) for name in moved)
    assert after["decoder.lifted_to_colour.weight"].abs().sum() > 0  # zero at the start


def test_a_trainable_prefix_that_names_nothing_is_an_error():
    from slotlifter_node.training.trainer import trainable_parameters

    model = torch.nn.Sequential(torch.nn.Linear(2, 2), torch.nn.Linear(2, 1))
    assert trainable_parameters(model, ("1.",)) == [model[1].weight, model[1].bias]
    assert not model[0].weight.requires_grad
    with pytest.raises(ValueError, match="'decoder.colour' names no parameter"):
        trainable_parameters(model, ("decoder.colour",))


@pytest.mark.slow  # seconds unloaded; minutes on a busy 2-core machine
def test_a_depth_input_encoder_trains_on_the_source_depth(straight_run, data_dir, tmp_path):
    config = tmp_path / "depth.yaml"
    config.write_text(yaml.safe_dump({**TINY, "model": {**TINY["model"], "encoder": {**TINY["model"]["encoder"], "depth_input": True}},
                                      "train": {**TINY["train"], "depth_input_dropout": 0.5, "warmup_steps": 0}}))
    out = tmp_path / "depth"
    options = TrainOptions(preset="tabletop-small", data=data_dir, out=out, config=config, steps=3,
                           init_from=straight_run / "checkpoints" / "step_0000020.pt")
    assert train(options) == 3
    assert _weights(latest_checkpoint(out))["encoder.depth_stem.weight"].abs().sum() > 0  # zero at the start: depth got through


def test_depth_dropout_hides_whole_views_from_the_encoder_and_nothing_from_the_guidance():
    from slotlifter_node.data.datasets import Batch
    from slotlifter_node.model.presets import load_preset
    from slotlifter_node.model.slotlifter import SlotLifter
    from slotlifter_node.training.trainer import _encoder_view
    from slotlifter_node.types import SourceViews

    def model(depth_input: bool) -> SlotLifter:
        tiny = {"model": {**TINY_MODEL, "encoder": {**TINY_MODEL["encoder"], "depth_input": depth_input}}}
        return SlotLifter(load_preset("tabletop-small", tiny).model)

    eye = torch.eye(4).expand(4, 3, 4, 4)
    source = SourceViews(torch.rand(4, 3, 3, 8, 8), torch.eye(3).expand(4, 3, 3, 3), eye, torch.ones(4, 3, dtype=torch.bool), torch.ones(4, 3, 8, 8))
    batch = Batch(("a", "b", "c", "d"), source, None, None, None, None, None, None)
    train_cfg = load_preset("tabletop-small", {"train": {"depth_input_dropout": 0.5}}).train
    torch.manual_seed(0)
    seen = _encoder_view(batch, model(True), train_cfg).source.depth
    hidden = seen.isnan().flatten(2).all(dim=-1)
    assert torch.equal(hidden, seen.isnan().flatten(2).any(dim=-1)) and 0 < hidden.sum() < 12  # whole views, some of them
    assert torch.isfinite(batch.source.depth).all()  # the guidance's copy keeps every view
    assert _encoder_view(batch, model(False), train_cfg) is batch


@pytest.mark.slow  # seconds unloaded; minutes on a busy 2-core machine
def test_eval_reports_every_metric_and_writes_panels(straight_run, data_dir, tmp_path):
    options = EvalOptions(
        checkpoint=straight_run / "checkpoints" / "step_0000020.pt", data=data_dir, split="test", out=tmp_path / "eval", refinement=MaskRefinement()
    )
    report = evaluate(options)
    assert report.step == 20 and len(report.scenes) == 1
    scene = report.scenes[0]
    assert len(scene.fg_ari) == 4 and len(scene.nv_fg_ari) == 2 and len(scene.psnr) == 2
    assert len(scene.refined_fg_ari) == 4 and len(scene.refined_nv_fg_ari) == 2  # novel views refined through the source views
    assert all(value is not None for value in vars(report.summary).values())
    written = json.loads((tmp_path / "eval" / "report.json").read_text())
    assert written["summary"]["psnr"] == pytest.approx(report.summary.psnr)
    assert written["refinement"]["colour_sigma"] == MaskRefinement().colour_sigma
    assert (tmp_path / "eval" / "panels" / f"{scene.scene_id}.png").is_file()
    without_source_colour = evaluate(replace(options, out=tmp_path / "eval-fast", source_colour=False))
    assert without_source_colour.scenes == report.scenes  # no score reads the source views' colour
    assert (tmp_path / "eval-fast" / "panels" / f"{scene.scene_id}.png").is_file()


@pytest.mark.slow  # seconds unloaded; minutes on a busy 2-core machine
def test_eval_reads_the_masks_at_the_measured_surface(straight_run, data_dir, tmp_path):
    checkpoint = straight_run / "checkpoints" / "step_0000020.pt"
    own = evaluate(EvalOptions(checkpoint=checkpoint, data=data_dir)).scenes[0]
    options = EvalOptions(checkpoint=checkpoint, data=data_dir, out=tmp_path / "eval", surface_masks=SurfaceMasks(), refinement=MaskRefinement())
    at_surface = evaluate(options).scenes[0]
    assert at_surface.psnr == own.psnr and at_surface.nv_depth_error == own.nv_depth_error  # colour and depth: the whole rays still
    assert (at_surface.ari, at_surface.nv_ari) != (own.ari, own.nv_ari)  # the masks are others
    assert len(at_surface.refined_fg_ari) == 4  # refined after
    assert json.loads((tmp_path / "eval" / "report.json").read_text())["surface_masks"]["half_width"] == SurfaceMasks().half_width
    with pytest.raises(ValueError, match="another evaluation.*surface_masks"):
        evaluate(replace(options, surface_masks=None, resume=True))
    sources_only = evaluate(EvalOptions(checkpoint=checkpoint, data=data_dir, surface_masks=SurfaceMasks(novel_views=False))).scenes[0]
    assert (sources_only.ari, sources_only.fg_ari) == (at_surface.ari, at_surface.fg_ari)  # source views at their depth
    assert (sources_only.nv_ari, sources_only.nv_fg_ari) == (own.nv_ari, own.nv_fg_ari)  # novel views on whole rays


def test_refined_scoring_of_a_few_views_is_refused():
    # novel views are refined from every encoded source view, so cheap validation cannot refine
    with pytest.raises(ValueError, match="needs every source view"):
        score_scene(None, None, 0.5, 5.0, views_per_role=1, refinement=MaskRefinement())


@pytest.mark.slow  # seconds unloaded; minutes on a busy 2-core machine
def test_eval_renders_with_the_asked_samples_per_ray(straight_run, data_dir):
    checkpoint = straight_run / "checkpoints" / "step_0000020.pt"
    own = evaluate(EvalOptions(checkpoint=checkpoint, data=data_dir))
    denser = evaluate(EvalOptions(checkpoint=checkpoint, data=data_dir, points_per_ray=2 * own.points_per_ray))
    assert denser.points_per_ray == 2 * own.points_per_ray
    assert denser.summary.psnr != pytest.approx(own.summary.psnr, abs=1e-9)  # the renders did change
    with pytest.raises(ValueError, match="points_per_ray"):
        EvalOptions(checkpoint=checkpoint, data=data_dir, points_per_ray=0)


@pytest.mark.slow  # seconds unloaded; minutes on a busy 2-core machine
def test_eval_resumes_the_report_it_left(straight_run, data_dir, tmp_path):
    options = EvalOptions(checkpoint=straight_run / "checkpoints" / "step_0000020.pt", data=data_dir, out=tmp_path / "eval")
    first = evaluate(options)
    path = tmp_path / "eval" / "report.json"
    stored = json.loads(path.read_text())
    stored["scenes"][0]["psnr"] = [99.0, 99.0]  # a scene already scored is read back, not rendered again
    path.write_text(json.dumps(stored))
    assert evaluate(replace(options, resume=True)).scenes[0].psnr == (99.0, 99.0)
    path.write_text(json.dumps({**stored, "scenes": []}))  # stopped before its first scene
    resumed = evaluate(replace(options, resume=True))
    assert resumed.scenes == first.scenes and json.loads(path.read_text())["summary"] == json.loads(json.dumps(asdict(first.summary)))
    path.write_text(json.dumps({**stored, "points_per_ray": 7}))
    with pytest.raises(ValueError, match="another evaluation.*points_per_ray: 7"):
        evaluate(replace(options, resume=True))
    path.write_text(json.dumps({**stored, "scenes": [{**stored["scenes"][0], "scene_id": "elsewhere"}]}))
    with pytest.raises(ValueError, match="scored scene elsewhere at position 0"):
        evaluate(replace(options, resume=True))
    with pytest.raises(ValueError, match="resume needs `out`"):
        EvalOptions(checkpoint=options.checkpoint, data=data_dir, resume=True)


@pytest.mark.slow  # seconds unloaded; minutes on a busy 2-core machine
def test_eval_through_an_unseen_rig(straight_run, data_dir):
    options = EvalOptions(checkpoint=straight_run / "checkpoints" / "step_0000020.pt", data=data_dir, rig=Path("calibration/rigs/sim-tabletop-8cam-ring.yaml"))
    report = evaluate(options, render=partial(rerender, data_dir))
    assert len(report.scenes[0].fg_ari) == 8  # the ring's cameras are the source views now
    assert len(report.scenes[0].psnr) == 2
    assert report.summary.refined_fg_ari is None and report.scenes[0].refined_fg_ari == ()  # not asked for


@pytest.mark.slow  # seconds unloaded; minutes on a busy 2-core machine
def test_sigint_checkpoints_and_stops(data_dir, overrides, tmp_path):
    out = tmp_path / "interrupted"
    config = tmp_path / "every_step.yaml"
    config.write_text(yaml.safe_dump({**TINY, "train": {**TINY["train"], "val_every": 1, "val_scenes": 1}}))
    command = [sys.executable, "-m", "slotlifter_node.training", "--preset", "tabletop-small", "--data", str(data_dir), "--out", str(out), "--config", str(config), "--steps", "100000"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 120
    while not (out / "metrics.jsonl").is_file() and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.2)
    process.send_signal(signal.SIGINT)
    output = process.communicate(timeout=120)[0].decode()
    assert process.returncode == 0, output
    checkpoint = latest_checkpoint(out)
    assert checkpoint is not None and 0 < int(checkpoint.stem.split("_")[1]) < 100000
    assert "SIGINT" in output


def test_training_loss_averages_passes_and_masks_missing_depth():
    rgb = torch.zeros(1, 2, 3)
    batch_target = torch.tensor([[[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]]])
    depth_target = torch.tensor([[2.0, float("nan")]])

    class FakeBatch:
        target_rgb, target_depth = batch_target, depth_target

    coarse = RenderOutput(rgb=rgb + 0.5, depth=torch.tensor([[1.0, 9.0]]), opacity=torch.ones(1, 2), slot_probs=torch.ones(1, 2, 1))
    fine = RenderOutput(rgb=rgb, depth=torch.tensor([[2.5, 9.0]]), opacity=torch.ones(1, 2), slot_probs=torch.ones(1, 2, 1), coarse=coarse)
    total, colour, depth = training_loss(fine, FakeBatch, depth_weight=0.1)
    # fine colour MSE 0.5, coarse 0.25; fine depth L1 0.5, coarse 1.0 (the NaN ray is ignored)
    assert colour.item() == pytest.approx(0.375) and depth.item() == pytest.approx(0.75)
    assert total.item() == pytest.approx(0.375 + 0.075)
    assert training_loss(fine, FakeBatch, depth_weight=0.0)[2] is None
    without_colour, colour, _ = training_loss(fine, FakeBatch, depth_weight=0.1, colour_weight=0.0)
    assert without_colour.item() == pytest.approx(0.075) and colour.item() == pytest.approx(0.375)


@pytest.mark.slow
def test_slot_guidance_and_adamw_train_with_a_finer_source_grid(data_dir, tmp_path):
    """Slot guidance (both parts), AdamW and source images larger than the targets, together."""
    guided = {
        "model": TINY_MODEL,
        "data": {"image_size": [48, 48], "target_size": [32, 32]},
        "train": {
            **TINY["train"], "optimizer": "adamw", "lr": 1e-3,
            "slot_guidance_weight": 1.0, "slot_guidance_position_weight": 3.0, "slot_guidance_render_weight": 1.0,
            "slot_guidance_distill_weight": 1.0,
        },
    }
    config = tmp_path / "guided.yaml"
    config.write_text(yaml.safe_dump(guided))
    out = tmp_path / "guided"
    assert train(_options(data_dir, config, out, steps=10)) == 10
    state = torch.load(latest_checkpoint(out), weights_only=False)
    assert state["config"]["train"]["optimizer"] == "adamw"
    assert "exp_avg" in next(iter(state["optimizer"]["state"].values()))  # AdamW's moments, not Lion's
    rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert rows[-1]["step"] == 10 and rows[-1]["train_loss"] > 0


def test_config_files_apply_in_order_and_a_bad_one_is_named(data_dir, tmp_path):
    recipe, change, bad = tmp_path / "recipe.yaml", tmp_path / "change.yaml", tmp_path / "bad.yaml"
    recipe.write_text(yaml.safe_dump({"train": {"lr": 1.0e-4, "seed": 3}}))
    change.write_text(yaml.safe_dump({"train": {"lr": 2.0e-4}, "model": {"decoder": {"density_activation": "softplus"}}}))
    bad.write_text(yaml.safe_dump({"train": {"lr": -1.0}}))
    preset = trainer._resolve_preset(TrainOptions(preset="tabletop-small", data=data_dir, out=tmp_path, config=(recipe, change)))
    assert (preset.train.lr, preset.train.seed, preset.model.decoder.density_activation) == (2.0e-4, 3, "softplus")
    with pytest.raises(ValueError, match=rf"{re.escape(str(bad))}: train: TrainConfig\.lr must be positive"):
        trainer._resolve_preset(TrainOptions(preset="tabletop-small", data=data_dir, out=tmp_path, config=(recipe, bad)))
