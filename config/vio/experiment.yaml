# The VIO options of `palsim experiment` runs, over the defaults (config/vio/vio.yaml). An
# experiment's `vio:` key names another file instead.
window:
  # The back end at 10 frames a second, as in LF-VIO's configuration for PALVIO (freq: 10); the
  # front end still tracks every frame.
  backend_rate_hz: 10
