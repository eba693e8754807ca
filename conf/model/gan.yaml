# Standard GAN on the on-target actions only.
defaults:
  - /schema/model@_here_: plain   # the types of this group's keys (gandi/config/schema.py)
  - _self_

name: gan
