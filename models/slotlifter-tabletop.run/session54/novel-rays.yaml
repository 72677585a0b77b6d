# Session 54: stage 10's partition run with every training ray drawn from the novel views (train.ray_views novel;
# the recipe's default draws from source and novel views alike). Laid over session44/edges10-ft.yaml (`--config`
# twice), from stage 9's file, seed 0: paired with stage 10's partition, the views the rays come from the only change.
# Why: stage 10's draws sit at NV-FG-ARI 0.865-0.878 on val 40-69, and no change to which rays of a view are drawn
# (objects, borders) has raised it; the novel views' masks are what the source views' images do not show directly.
train:
  ray_views: novel
