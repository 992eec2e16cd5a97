# Calibrates scenarios/direct-blur.yaml's recording with the direct camera error: from the images'
# grey levels, starting from the corner calibration of the same data; the exposure time from the
# motion blur, the vignetting and the PSF estimated with every frame (effect psf; without it the
# kernel is held at the rests' estimate).
#   vical simulate --scenario profiles/scenarios/direct-blur.yaml --out /tmp/direct
#   vical calibrate --profile profiles/sim-direct.yaml --data /tmp/direct --out /tmp/direct-out
schema_version: 1
model:
  imu_model: basic
  camera_error: direct
  effects: [time-offset, exposure-time, vignetting, psf]
direct:
  psf_size: 5
  psf_step_px: 0.75     # the kernel reaches +-1.9 px: 0.7 px of defocus on a pixel's box
  max_pixels: 1500
