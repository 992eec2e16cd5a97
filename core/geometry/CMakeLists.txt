vical_add_library(geometry SOURCES manifolds.cc PUBLIC_LINK Eigen3::Eigen Ceres::ceres vical_util)
