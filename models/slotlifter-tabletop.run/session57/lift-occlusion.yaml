# Session 57: a point's lifted feature leaves out the source views whose measured depth puts a surface more than 0.05
# model units (1.5 cm) in front of it (lifting.occlusion_margin; points every view has hidden keep all views). With
# session44/edges10-ft.yaml, from stage 9's file: stage 10's partition recipe with this one change.
model:
  lifting:
    occlusion_margin: 0.05
