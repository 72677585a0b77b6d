# Session 59 trial: session58/ship.yaml's settings, with the colour's surface search taking the nearest crossing of a
# source view's depth mesh where a ray crosses one (SurfaceSearch.mesh_span; no parameters).
model:
  decoder:
    surface_search:
      mesh_span: 0.03
