name: tabletop-small
model:
  encoder:
    feature_dim: 32
    stem_width: 32
    stage_widths:
    - 32
    - 64
    - 128
    stage_blocks:
    - 2
    - 2
    - 2
  slot_attention:
    num_slots: 8
    slot_dim: 128
    iterations: 3
    mlp_ratio: 4
    drop_path: 0.2
    normalisation_offset: 1.0
  lifting:
    point_dim: 64
    view_aggregation: mean_var
    pe_frequencies: 10
  decoder:
    num_blocks: 4
    num_heads: 4
    ffn_ratio: 4
    self_attention_width_ratio: 4
    drop_path: 0.2
    colour_hidden: 64
    colour_layers: 4
  sampling:
    num_points: 32
    num_fine_points: 0
    spacing_scale: 25.0
data:
  image_size:
  - 64
  - 64
  num_source_views: 4
  near: 0.5
  far: 5.0
train:
  scene_batch: 2
  ray_batch: 128
  max_steps: 12000
  lr: 0.0002
  weight_decay: 0.001
  warmup_steps: 300
  lr_half_life: 6000
  min_lr_factor: 0.02
  grad_clip: 0.5
  slot_noise_steps: 3000
  lift_anneal_steps: 4000
  lift_keep_start: 0.01
  locality_steps: 12000
  background_box: 1.0
  background_floor: -0.35000000000000003
  depth_loss_weight: 0.1
  ray_views: all
  seed: 0
  log_every: 25
  val_every: 500
  val_scenes: 3
  checkpoint_every: 250
  keep_checkpoints: 3
