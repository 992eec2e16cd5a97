vical_add_library(simulation SOURCES scenario.cc simulator.cc study.cc render.cc PUBLIC_LINK vical_pipeline vical_io)
