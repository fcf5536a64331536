"""The paper's reported numbers (Tables 2–5, §5.3), printed *beside* our measurements in the
report as targets. They are never used as, or mixed into, a result.

Keys: table → row name → metric. Success rates in %, times in s, energies in J.
"""

from __future__ import annotations

PAPER: dict[str, dict[str, dict[str, float]]] = {
    "basic": {  # Table 2: GraspPlace
        "TDHL-RL": {"success": 94.3, "time_s": 2.8, "energy_j": 12.5},
        "DQN": {"success": 72.6, "time_s": 4.5, "energy_j": 18.2},
        "PPO": {"success": 78.5, "time_s": 4.1, "energy_j": 16.8},
        "Single-Modal RL": {"success": 81.2, "time_s": 3.6, "energy_j": 14.3},
        "Traditional HL-RL": {"success": 85.7, "time_s": 3.2, "energy_j": 13.8},
    },
    "slippery": {  # Table 3, left: SlipperyVibration
        "TDHL-RL": {"success": 87.6, "time_s": 4.2, "energy_j": 18.6},
        "DQN": {"success": 55.3, "time_s": 6.8, "energy_j": 25.4},
        "PPO": {"success": 62.4, "time_s": 6.1, "energy_j": 23.5},
        "Single-Modal RL": {"success": 70.1, "time_s": 5.3, "energy_j": 20.2},
        "Traditional HL-RL": {"success": 75.2, "time_s": 4.9, "energy_j": 19.8},
    },
    "assembly": {  # Table 3, right: PegInHole
        "TDHL-RL": {"success": 82.3, "time_s": 5.1, "energy_j": 22.3},
        "DQN": {"success": 48.7, "time_s": 8.3, "energy_j": 30.1},
        "PPO": {"success": 54.2, "time_s": 7.5, "energy_j": 27.8},
        "Single-Modal RL": {"success": 61.5, "time_s": 6.2, "energy_j": 24.6},
        "Traditional HL-RL": {"success": 68.4, "time_s": 5.8, "energy_j": 23.1},
    },
    "stress": {  # Table 4
        "TDHL-RL": {"success": 62.1, "time_s": 6.8, "energy_j": 25.7},
        "DQN": {"success": 36.8, "time_s": 9.5, "energy_j": 32.4},
        "PPO": {"success": 41.2, "time_s": 8.7, "energy_j": 30.1},
        "Single-Modal RL": {"success": 45.7, "time_s": 7.9, "energy_j": 28.3},
        "Traditional HL-RL": {"success": 50.3, "time_s": 7.2, "energy_j": 26.9},
    },
    "sota": {  # Table 5 (complex assembly); convergence in the paper's (unstated) steps
        "TDHL-RL": {"success": 82.3, "convergence_steps": 8000, "time_s": 5.1},
        "TactGNN-inspired": {"success": 76.5, "convergence_steps": 10000, "time_s": 6.2},
        "Bi-Touch-inspired": {"success": 72.1, "convergence_steps": 12000, "time_s": 6.8},
        "Tactile-RL-inspired": {"success": 68.4, "convergence_steps": 15000, "time_s": 7.5},
    },
    "ablation_basic": {  # Figure 3
        "TDHL-RL": {"success": 94.3},
        "TDHL-RL w/o MF": {"success": 82.1},
        "TDHL-RL w/o AA": {"success": 85.6},
        "TDHL-RL w/o MF&AA": {"success": 78.3},
    },
    "ablation_complex": {  # Figure 4
        "TDHL-RL": {"success": 87.6},
        "TDHL-RL w/o MF": {"success": 69.4},
        "TDHL-RL w/o AA": {"success": 72.3},
        "TDHL-RL w/o MF&AA": {"success": 65.1},
    },
}
