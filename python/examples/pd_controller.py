"""Fly flight_L012 (the paper's first flight test) with a Python controller and compare it with
the built-in proposed controller.

The Python controller is a plain cascade: a PD law on the load velocity error gives a desired
acceleration, hence a thrust vector and a desired attitude; a PD law on the attitude gives the
body torque; the exact quad-X allocation gives the rotor thrusts. It knows nothing of the swing
(no swing damping, no hook offset), so it shows what the paper's controller adds.

    python python/examples/pd_controller.py [--plant analytic] [--duration 55]
"""

import argparse

import numpy as np

import uosl


def make_pd_controller(sc):
    v = sc.vehicle
    m = v["uav_mass"] + v["load_mass"]
    g = v["gravity"]
    inertia = np.array(v["uav_inertia"])
    a = v["arm_length"] / np.sqrt(2.0)
    c = v["torque_ratio"]
    f_max = v["max_rotor_thrust"]
    kv = np.array([1.5, 1.5, 3.0])  # 1/s: load velocity error -> acceleration
    kp_att, kd_att = 40.0, 12.0  # 1/s², 1/s: attitude PD (per unit inertia)

    def controller(estimate, reference, t):
        # Outer loop: the desired acceleration of the whole vehicle (NED), gravity included.
        load_velocity = estimate["uav_velocity"]  # the UAV's velocity stands in for the load's
        acc = kv * (reference["load_velocity"] - load_velocity) + reference["load_acceleration"]
        thrust_vector = m * (acc - np.array([0.0, 0.0, g]))  # the force the rotors must give
        up = -thrust_vector[2]
        yaw = reference["yaw"]
        # Small-angle attitude for the horizontal force (NED, ZYX Euler angles).
        fn, fe = thrust_vector[0], thrust_vector[1]
        cy, sy = np.cos(yaw), np.sin(yaw)
        pitch_d = np.clip(np.arctan2(-(fn * cy + fe * sy), up), -0.5, 0.5)
        roll_d = np.clip(np.arctan2(-fn * sy + fe * cy, up), -0.5, 0.5)
        err = np.array([roll_d, pitch_d, yaw]) - estimate["attitude"]
        torque = inertia * (kp_att * err - kd_att * estimate["attitude_rates"])
        # Exact quad-X allocation (docs/controller.md 3 step 15).
        f = up / 4.0
        tx, ty, tz = torque[0] / (4 * a), torque[1] / (4 * a), torque[2] / (4 * c)
        thrusts = np.array([f - tx + ty + tz, f + tx - ty + tz, f + tx + ty - tz, f - tx - ty - tz])
        return np.clip(thrusts, 0.0, f_max)

    return controller


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--plant", default="analytic", choices=["analytic", "rapier"])
    ap.add_argument("--duration", type=float, default=None, help="seconds (default: the scenario's 55 s)")
    a = ap.parse_args()
    edits = {"plant.kind": a.plant}
    if a.duration:
        edits["duration"] = a.duration
    sc = uosl.load_scenario(uosl.bundled_scenario("flight_L012"), set=edits)
    mine = uosl.simulate(sc, controller=make_pd_controller(sc))
    paper = uosl.simulate(sc, controller="proposed")
    print(f"flight_L012 on {a.plant}, {sc.duration:g} s")
    print(f"{'':28}{'Python PD':>12}{'proposed':>12}")
    for name, label in [("beta", "max |beta| [deg]"), ("alpha", "max |alpha| [deg]")]:
        print(f"{label:28}{np.degrees(np.max(np.abs(mine.trajectory[name]))):12.2f}"
              f"{np.degrees(np.max(np.abs(paper.trajectory[name]))):12.2f}")
    for key in ["swing_rms_beta_deg", "swing_rms_alpha_deg"]:
        if key in paper.metrics:
            print(f"{key:28}{mine.metrics.get(key, float('nan')):12.3f}{paper.metrics[key]:12.3f}")


if __name__ == "__main__":
    main()
