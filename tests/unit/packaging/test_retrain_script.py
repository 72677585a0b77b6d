"""tools/retrain_tabletop.sh, the README's two-line retraining: its chain of stages is whole (every
recipe file exists, every stage starts from a file an earlier one writes) and ends in the
evaluation of the file it exports. The stages themselves are the trainer's, tested elsewhere."""

import shlex
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]


def _printed_commands(*args: str) -> list[list[str]]:
    printed = subprocess.run(["bash", "tools/retrain_tabletop.sh", "--print", *args], cwd=ROOT, capture_output=True, text=True, check=True)
    return [shlex.split(line) for line in printed.stdout.splitlines()]


def _flag(command: list[str], name: str) -> str | None:
    return command[command.index(name) + 1] if name in command else None


def test_every_stage_starts_from_a_file_an_earlier_stage_writes(tmp_path):
    written = set()
    for command in _printed_commands("DATA", str(tmp_path)):
        if command[:2] == ["slotlifter", "train"]:
            assert (ROOT / _flag(command, "--config")).is_file(), command
            assert _flag(command, "--data") == "DATA"
            init = _flag(command, "--init-from")
            assert init is None or init in written, f"{init} is read before any stage writes it"
            written.add(f"{_flag(command, '--out')}/checkpoints/step_{int(_flag(command, '--steps')):07d}.pt")
        elif command[:2] == ["python", "tools/set_model_options.py"]:
            assert command[2] in written and (ROOT / _flag(command, "--config")).is_file(), command
            written.add(_flag(command, "--out"))
        elif command[:2] == ["slotlifter", "pseudo-labels"]:
            written.add(_flag(command, "--out"))
        else:
            assert command[:2] == ["slotlifter", "eval"] and _flag(command, "--checkpoint") in written, command
    assert command[:2] == ["slotlifter", "eval"] and _flag(command, "--split") == "test"


def test_only_the_first_stage_starts_from_random_weights(tmp_path):
    trains = [c for c in _printed_commands("DATA", str(tmp_path)) if c[:2] == ["slotlifter", "train"]]
    assert ["--init-from" in c for c in trains] == [False] + [True] * (len(trains) - 1)


def test_the_stages_with_labels_read_the_labels_the_script_makes(tmp_path):
    commands = _printed_commands("DATA", str(tmp_path))
    labels = _flag(commands[0], "--out")
    assert {_flag(c, "--pseudo-labels") for c in commands if "--pseudo-labels" in c} == {labels}


def test_a_finished_stage_is_skipped_and_a_stopped_one_resumes(tmp_path):
    (tmp_path / "scratch" / "checkpoints").mkdir(parents=True)
    (tmp_path / "scratch" / "checkpoints" / "step_0005000.pt").touch()
    (tmp_path / "depth" / "checkpoints").mkdir(parents=True)
    (tmp_path / "depth" / "checkpoints" / "step_0000250.pt").touch()
    trains = {_flag(c, "--out"): c for c in _printed_commands("DATA", str(tmp_path)) if c[:2] == ["slotlifter", "train"]}
    assert str(tmp_path / "scratch") not in trains
    depth = trains[str(tmp_path / "depth")]
    assert "--resume" in depth and "--init-from" not in depth
    assert "--init-from" in trains[str(tmp_path / "colour")]


def test_a_misplaced_print_or_a_third_argument_runs_nothing(tmp_path):
    for args in (["DATA", str(tmp_path), "--print"], ["DATA", str(tmp_path), "extra"]):
        refused = subprocess.run(["bash", "tools/retrain_tabletop.sh", *args], cwd=ROOT, capture_output=True, text=True)
        assert refused.returncode == 2 and "retrain_tabletop.sh:" in refused.stderr, refused
        assert not any(tmp_path.iterdir()), "a refused call made files"


def test_also_lays_its_file_over_every_training_stage_and_no_export(tmp_path):
    change = tmp_path / "change.yaml"
    change.write_text("model: {decoder: {density_activation: softplus}}\n")
    commands = _printed_commands("--also", str(change), "DATA", str(tmp_path / "runs"))
    trains = [c for c in commands if c[:2] == ["slotlifter", "train"]]
    assert trains and all([flag for flag, value in zip(c, c[1:]) if value == str(change)] == ["--config"] for c in trains)
    assert all(str(change) not in c for c in commands if c[:2] != ["slotlifter", "train"])
