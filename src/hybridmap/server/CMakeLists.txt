hybridmap_module(
    server SOURCES offline_run.cc DEPS hybridmap::mapping hybridmap::io hybridmap::core)
