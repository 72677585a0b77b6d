"""Preset overrides that shrink tabletop-small to a model that trains in seconds on a loaded CPU;
shared by the training tests."""

TINY_MODEL = {
    "encoder": {"feature_dim": 8, "stem_width": 8, "stage_widths": [8, 8, 8], "stage_blocks": [1, 1, 1]},
    "slot_attention": {"num_slots": 4, "slot_dim": 16},
    "lifting": {"point_dim": 16},
    "decoder": {"num_blocks": 1, "colour_hidden": 8, "colour_layers": 1},
    "sampling": {"num_points": 8},
}
