vical_add_library(spline SOURCES uniform_bspline.cc PUBLIC_LINK Eigen3::Eigen vical_util)
