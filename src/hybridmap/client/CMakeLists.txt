hybridmap_module(client
  SOURCES replay.cc
  DEPS hybridmap::net hybridmap::io hybridmap::core)
