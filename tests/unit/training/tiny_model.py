"""Preset overrides that shrink tabletop-small to a model that trains in seconds on a loaded CPU;
shared by the training tests."""

TINY_MODEL = {
    "encoder": {"feature_dim": 8, "stem_width": 8, "stage_widths": [8, 8, 8], "stage_blocks": [1, 1, 1]},
    "slot_attention": {"num_slots": 4, "slot_dim": 16},
    "lifting": {"point_dim": 16},
    "decoder": {"num_blocks": 1, "colour_hidden": 8, "colour_layers": 1},
    "sampling": {"num_points": 8},
}

TINY_RIG = "calibration/rigs/sim-tabletop-4cam.yaml"


def generate_tiny_dataset(out):
    """Three simulated 32x32 scenes (one each for train, val and test) with two novel views, into `out`."""
    from slotlifter_sim.config import GenerateConfig
    from slotlifter_sim.generate import generate_dataset

    generate_dataset(GenerateConfig(rig_path=TINY_RIG, scenes=3, size=32, novel_views=2, workers=1, val_scenes=1, test_scenes=1), out, progress=False)
    return out
