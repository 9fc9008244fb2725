"""Numbers the dissertation publishes (chapters VII and IX), for side-by-side reports.

Only what the text prints, as printed (degrees and deg/s where it uses them). Where
the print is inconsistent the value is kept and the inconsistency noted.
"""

from typing import Any

__all__ = ["TABLE_7_1", "TABLE_7_2", "TABLE_7_3", "SECTION_7_1_3", "SECTION_7_2_2", "CONTROL_BANDWIDTH_HZ", "FIGURES"]

#: Table 7.1: exact and estimated link masses (kg) and lengths (m), maximum mass errors (kg).
TABLE_7_1: dict[str, Any] = {
    "exact_masses_kg": [3.0, 2.0],
    "estimated_masses_kg": [2.5, 2.5],
    "max_mass_error_kg": [0.88, 0.76],
    "lengths_m": [0.375, 0.25],
}

#: Table 7.2: PID gains of tests 1-5.
TABLE_7_2: dict[str, Any] = {
    "kp": [100, 150, 200, 250, 300],
    "kd": [20, 30, 40, 50, 60],
    "ki": [500, 750, 1000, 1250, 1500],
}

#: Table 7.3: sliding mode controller parameters, joints 1 and 2.
TABLE_7_3: dict[str, Any] = {"lambda": [250.0, 250.0], "n": [0.025, 0.030], "k": [120.0, 70.0]}

#: Section 7.1.3: the SMFC bound computation as printed.
SECTION_7_1_3: dict[str, Any] = {
    "beta_min": [0.456, 0.456],
    "beta_max": [0.9012, 0.9012],
    "G": [1.56, 1.56],
    "beta": [1.406, 1.406],
    "F": [64.0, 64.0],
    "U": [10.0, 10.0],
    "M_off": {"M12": 2.0, "M21": 5.0},
    "eta": [1.0, 1.0],
    "Q": [1.0, 1.0],
    "velocity_range_deg_s": 17.5,
    "K_Fz_max": [150.4, 157.0],
}

#: Section 7.2.2: maximum (signed) errors on the difficult trajectory. The SMC and SMFC
#: rows are the same numbers twice in the print.
SECTION_7_2_2: dict[str, Any] = {
    "pid": {"position_deg": [-1.9e-2, -6.1e-2], "velocity_deg_s": [-0.179, 0.511]},
    "smc": {"position_deg": [-2.41e-2, -1.58e-2], "velocity_deg_s": [0.095, 0.215]},
    "smfc": {"position_deg": [-2.41e-2, -1.58e-2], "velocity_deg_s": [0.095, 0.215]},
}

#: Chapter VII: the "control bandwidth" the text gives instead of a sample rate.
CONTROL_BANDWIDTH_HZ = 400.0

#: Figures of chapters VII and IX: number -> (title, config, plot file).
FIGURES: dict[str, Any] = {
    "7.1": ("Desired position, difficult trajectory", "ch7_pid_test1", "positions.png"),
    "7.2": ("Actual position, PID", "ch7_pid_test1", "positions.png"),
    "7.3": ("Actual position, SMC", "ch7_smc", "positions.png"),
    "7.4": ("Actual position, SMFC", "ch7_smfc", "positions.png"),
    "7.5": ("Desired velocity, difficult trajectory", "ch7_pid_test1", "velocities.png"),
    "7.6": ("Actual velocity, PID", "ch7_pid_test1", "velocities.png"),
    "7.7": ("Actual velocity, SMC", "ch7_smc", "velocities.png"),
    "7.8": ("Actual velocity, SMFC (printed as a second 7.6)", "ch7_smfc", "velocities.png"),
    "7.9": ("Position errors, PID", "ch7_pid_test1", "position_errors.png"),
    "7.10": ("Position errors, SMC", "ch7_smc", "position_errors.png"),
    "7.11": ("Position errors, SMFC", "ch7_smfc", "position_errors.png"),
    "7.12": ("Velocity errors, PID", "ch7_pid_test1", "velocity_errors.png"),
    "7.13": ("Velocity errors, SMC", "ch7_smc", "velocity_errors.png"),
    "7.14": ("Velocity errors, SMFC", "ch7_smfc", "velocity_errors.png"),
    "7.15": ("Joint torques, SMC", "ch7_smc", "torques.png"),
    "7.16": ("Joint torques, SMFC", "ch7_smfc", "torques.png"),
    "7.17": ("Joint torques, PID", "ch7_pid_test1", "torques.png"),
    "7.18": ("Position errors, SMC, payload", "ch7_smc_payload", "position_errors.png"),
    "7.19": ("Position errors, SMFC, payload", "ch7_smfc_payload", "position_errors.png"),
    "7.20": ("Velocity errors, SMC, payload", "ch7_smc_payload", "velocity_errors.png"),
    "7.21": ("Velocity errors, SMFC, payload", "ch7_smfc_payload", "velocity_errors.png"),
    "7.22": ("Joint torques, SMC, payload", "ch7_smc_payload", "torques.png"),
    "7.23": ("Joint torques, SMFC, payload", "ch7_smfc_payload", "torques.png"),
    "9.3": ("Filtering position errors q_hat - q", "ch9_tarek", "filter_position_errors.png"),
    "9.4": ("Filtering velocity errors v_hat - v", "ch9_tarek", "filter_velocity_errors.png"),
}
