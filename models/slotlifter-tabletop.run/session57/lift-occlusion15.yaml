# Session 57: lift-occlusion.yaml with a margin of 0.15 model units (4.5 cm), tried on stage 10's weights untrained only.
model:
  lifting:
    occlusion_margin: 0.15
