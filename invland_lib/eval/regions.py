"""The rows and columns of the (V, phi) grid that the paper's two stated conclusions compare
(docs/reference.md §8.3); the claims judge a map with them and the hardware twin reads its latency
sweep the same way. The trend regions of Fig. 4a are ``invland_lib.facts.REGIONS``."""

#: Velocity dominant (paper Sec. IV): the fast rows (V >= 3.0 m/s) against the slow ones (V <= 2.0).
DOMINANT_FAST_V_MPS = 3.0
DOMINANT_SLOW_V_MPS = 2.0
#: Low angles most robust (Sec. III-A, IV): at V <= 2.5 m/s, the low angles (phi <= 52.5 deg)
#: against the steep ones (phi >= 67.5).
ROBUST_V_MAX_MPS = 2.5
ROBUST_LOW_PHI_MAX_DEG = 52.5
ROBUST_STEEP_PHI_MIN_DEG = 67.5
