# Session 53: the encoder reads the rig's measured depth (each source pixel's surface point and a has-depth flag)
# through its zero-initialised stem branch. Laid over a recipe (`--config` twice) so that a fine-tune from a file
# trained without depth starts as that file and learns what the depth adds: the RGB-D labels the partition learns
# from are cut where depth and colour change, and the model, reading colour alone, fits them at 0.85 where they
# score 0.95 (session 36).
model:
  encoder:
    depth_input: true
