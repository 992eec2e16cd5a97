vical_add_library(simulation SOURCES scenario.cc simulator.cc study.cc PUBLIC_LINK vical_pipeline vical_io)
