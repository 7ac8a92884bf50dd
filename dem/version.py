"""The model version: part of every run's cache key. Change it only when results change.

History: 1, the first campaign; 2, runs record each particle's first contact with the deck
(``landing_time``) and Eq. 10 under every reading of its t (the trajectories are those of 1)."""
MODEL_VERSION = "2"
