# The Qt desktop application comes with its own issue; it is built only with VICAL_GUI=ON.
if(VICAL_GUI)
  message(FATAL_ERROR "VICAL_GUI=ON: the Qt desktop application is not part of this version yet")
endif()
