vical_add_library(util SOURCES error.cc memory.cc progress.cc atomic_file.cc process.cc)
