# The Doc 29 segment method without lateral attenuation and engine installation.
defaults:
  - doc29
  - _self_
model: simple
