# Session 32: the source views' measured depth in rendering, set on trained weights with
# tools/set_model_options.py (no parameters): density carved where a source view measured a surface
# more than 0.1 model units (3 cm) behind the point (decoder.free_space_margin), and a source view
# left out of the colour blend and the unseen fill where it measured a surface more than 0.3 units
# (9 cm) in front of the point (decoder.occlusion_margin). Margins picked on val scenes 0-2 (free
# space 0.01 / 0.03 / 0.1) and 0-9 (occlusion 0.1 / 0.3).
model:
  decoder:
    free_space_margin: 0.1
    occlusion_margin: 0.3
