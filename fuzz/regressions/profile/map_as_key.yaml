# TÎs initiŸ“–‹ed f_del%ay: 3.0e-5
? gravity_target: [0.,00.0]
otatiimon ads: M
