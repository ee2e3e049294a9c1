# The per-frame pipeline shared by `run` and `serve`: between {depth, people, mapping} and
# {net, server}.
hybridmap_module(pipeline
  SOURCES pipeline_options.cc frame_pipeline.cc map_people_masks.cc
  DEPS hybridmap::mapping hybridmap::depth hybridmap::people hybridmap::io hybridmap::core)
