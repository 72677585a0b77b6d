model:
  encoder:
    detail_map: true
