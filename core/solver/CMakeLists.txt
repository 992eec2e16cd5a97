vical_add_library(solver SOURCES solver.cc PUBLIC_LINK vical_estimator Ceres::ceres)
