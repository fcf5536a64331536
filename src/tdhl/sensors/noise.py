"""How the channels' Gaussian noise is set, and how to measure it (:func:`measured_snr_db`).

Each channel applies its noise inside its own corruption chain (robosuite-style; the compiled
loops in ``_kernels.py`` and ``thermal.py`` implement it). Noise power is set
relative to the channel's *signal* power, tracked online as an exponential moving average of the
clean signal's mean square (time constant ``tau_s``), so a configured SNR of 20 dB means the
recorded noise power is 1 % of the recorded signal power over any stretch longer than ``tau_s``
(paper §4.1.1 / §4.2: "Gaussian noise with SNR = 20 dB"). The average is bias-corrected (divided
by its weight sum, as Adam does), so it is right from the first sample instead of ramping up from
zero. A small absolute floor keeps a quiet channel from being unrealistically noise-free.
"""

from __future__ import annotations

import math

import numpy as np

from tdhl.arrays import Array


def measured_snr_db(clean: Array, noisy: Array) -> float:
    """SNR (dB) of a recording: clean-signal power over the power of ``noisy - clean``."""
    err = np.asarray(noisy, dtype=float) - np.asarray(clean, dtype=float)
    p_sig = float(np.mean(np.square(clean)))
    p_err = float(np.mean(np.square(err)))
    if p_err == 0.0:
        return math.inf
    return 10.0 * math.log10(p_sig / p_err)
