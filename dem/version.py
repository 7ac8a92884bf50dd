"""The model version: part of every run's cache key. Change it only when results change.

History: 1, the first campaign; 2, runs record each particle's first contact with the deck
(``landing_time``) and Eq. 10 under every reading of its t (the trajectories are those of 1);
3, the implicit normal damping takes the other forces on the two bodies into its end-of-step
velocity (a contact at rest carries its load by its elastic force alone), the clumps' rotation
by a series instead of libm's sine and cosine, fewer divisions per contact: other last bits,
the same statistics (``dem.study.versions`` compares the two)."""
MODEL_VERSION = "3"
