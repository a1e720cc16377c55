# photongate_detect: linear-mode and Geiger-mode focal-plane detector models (issue 4).
# Not built yet: nothing here until the detector stage lands.
