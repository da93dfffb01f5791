"""The physics of a chute flow, as pure functions over numpy arrays: parameters and their
calibration, the scene's geometry, profiles and their coarse-graining, steadiness, statistical
errors, the friction law and the paper's claims. The bottom layer: imports nothing of lib."""
