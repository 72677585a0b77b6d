train:
  slot_guidance_slot_cost: 0.2
  val_scenes: 6
