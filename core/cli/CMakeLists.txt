# Command-line support shared by every command of the `vical` executable, built-in (app/) or
# registered by a plugin (plugins/lcm, the rosbag source): option parsing, the terminal progress
# printer, the stop request and the profile a command line describes. No Qt, VTK or LCM.
vical_add_library(cli
  SOURCES args.cc progress_printer.cc command_line.cc
  PUBLIC_LINK vical_pipeline vical_util
  PRIVATE_LINK CLI11::CLI11)
