"""What the plants of a closed-loop run did with the law's commands (``plant:`` section).

:func:`plant_summary` reads the run's plant report (``Result.sample_summary.plant_report``
(2 n, :data:`~uavland.solvers.plant_loop.PLANT_WIDTH`), accumulated over every control sample,
:func:`uavland.solvers.plant_loop.commit_plants`), so it does not depend on how many rows the
run recorded: per quadrotor UAV the time each limit acted, its peak tilt, rotor speed and body
rate, its longest stretch at full thrust; per car platform the time it could not follow the
law's lateral or vertical command or was at its acceleration or steering limit. summary.json
and a sweep's rows carry it; a point-mass run has none.
"""

from __future__ import annotations

import math

__all__ = ["plant_summary", "plant_columns", "plant_check_items"]


def plant_summary(result) -> dict | None:
    """The plant part of summary.json (JSON-ready), or None for a point-mass run (or a run
    whose plant report is absent: a file written before the ``plant:`` section)."""
    plant = result.scenario.plant
    summary = getattr(result, "sample_summary", None)
    report = getattr(summary, "plant_report", None)
    if plant.point_mass or report is None:
        return None
    from uavland.solvers import plant_loop as pl  # numba: only for a run that has plants

    n = result.n
    out: dict = {"uav_model": plant.uav.model, "platform_model": plant.platform.model}
    if plant.uav.model == "quadrotor":
        w_max = plant.uav.quadrotor_params().rotor_speed_max
        out["vehicle"] = plant.uav.vehicle_name
        out["uav_dynamics"] = plant.uav.dynamics  # compiled, or RotorPy's own Multirotor
        if plant.uav.dynamics == "rotorpy":
            out["rotorpy_integrator"] = plant.uav.integrator_kwargs or {"method": "RK45"}
        out["uavs"] = [
            {
                "uav": i,
                "peak_tilt_deg": math.degrees(r[pl.Q_MAX_TILT]),
                "peak_rotor_fraction": r[pl.Q_PEAK_ROTOR] / w_max,
                "peak_body_rate_rad_s": r[pl.Q_PEAK_RATE],
                "thrust_limit_s": r[pl.Q_T_THRUST],
                "rotor_clip_s": r[pl.Q_T_ROTOR],
                "tilt_limit_s": r[pl.Q_T_TILT],
                "thrust_floor_s": r[pl.Q_T_FLOOR],
                "longest_full_thrust_s": r[pl.Q_SAT_MAX],
                "event_path_error_m": r[pl.Q_PATH_DEV],
            }
            for i, r in ((i, report[i].tolist()) for i in range(n))
        ]
    if plant.platform.model == "car":
        out["platforms"] = [
            {
                "platform": i,
                "lateral_not_followed_s": r[pl.C_T_LATERAL],
                "vertical_not_followed_s": r[pl.C_T_VERTICAL],
                "accel_limit_s": r[pl.C_T_ACCEL],
                "steer_limit_s": r[pl.C_T_STEER],
            }
            for i, r in ((i, report[n + i].tolist()) for i in range(n))
        ]
    return out


def plant_columns(result) -> dict:
    """A sweep row's plant columns (the worst body of each kind), {} for a point-mass run."""
    s = plant_summary(result)
    if s is None:
        return {}
    cols: dict = {}
    if "uavs" in s:
        for key in ("peak_tilt_deg", "peak_rotor_fraction", "thrust_limit_s", "rotor_clip_s"):
            cols[f"plant_{key}"] = max(u[key] for u in s["uavs"])
    if "platforms" in s:
        for key in ("lateral_not_followed_s", "steer_limit_s"):
            cols[f"car_{key}"] = max(p[key] for p in s["platforms"])
    return cols


def plant_check_items(scenario, accel, platform_speed) -> list:
    """``uavland check``'s lines for the scenario's plants (none for point masses): the law's
    commands at t = 0, accel (2 n, 3) m/s^2 (UAVs, then platforms), against what a quadrotor can
    give (its thrust with every rotor at rotor_speed_max, its tilt limit, the thrust floor of
    its low-level loop) and what a car can follow (its acceleration and speed limits; its
    height is held). platform_speed (n,) m/s: the platforms' initial speeds. Each line is the
    fields of a :class:`~uavland.analysis.feasibility.CheckItem` (name, value, limit, ok,
    text)."""
    import numpy as np

    plant, n = scenario.plant, scenario.n
    items = []
    if plant.uav.model == "quadrotor":
        from uavland.plants.quadrotor import NUM_ROTORS, LowLevelSettings

        q = plant.uav.quadrotor_params()
        f = accel[:n] + np.array([0.0, 0.0, q.g])  # the specific thrust each UAV needs
        top = NUM_ROTORS * q.k_eta * q.rotor_speed_max**2 / q.mass
        need = np.linalg.norm(f, axis=-1)
        i = int(np.argmax(need))
        text = f"{plant.uav.vehicle_name} thrust needed at t = 0: {need[i]:.4g} m/s^2 (uav {i});"
        text = f"{text} all rotors at their maximum give {top:.4g} m/s^2"
        items.append(("plant_thrust", float(need[i]), top, bool(need[i] <= top), text))
        tilt = np.degrees(np.arccos(np.clip(f[:, 2] / np.maximum(need, 1e-300), -1.0, 1.0)))
        i = int(np.argmax(tilt))
        limit = plant.uav.max_tilt
        text = f"thrust tilt at t = 0: {tilt[i]:.4g} deg (uav {i}); plant limit {limit:g} deg"
        items.append(("plant_tilt", float(tilt[i]), limit, bool(tilt[i] <= limit), text))
        floor = (LowLevelSettings().floor_fraction - 1.0) * q.g
        down = accel[:n, 2]
        i = int(np.argmin(down))
        text = (
            f"uav vertical command at t = 0: {down[i]:.4g} m/s^2 (uav {i}); a quadrotor "
            f"follows down to {floor:.4g} m/s^2 (its thrust floor)"
        )
        items.append(("plant_floor", float(down[i]), floor, bool(down[i] >= floor), text))
    if plant.platform.model == "car":
        car = plant.platform.car
        flat = np.linalg.norm(accel[n:, :2], axis=-1)
        i = int(np.argmax(flat))
        top_car = max(car.max_accel, car.max_brake)
        ok = bool(flat[i] <= top_car)
        text = (
            f"car horizontal command at t = 0: {flat[i]:.4g} m/s^2 (platform {i}); "
            f"limits {car.max_accel:g} m/s^2 accelerating, {car.max_brake:g} braking"
        )
        items.append(("car_accel", float(flat[i]), top_car, ok, text))
        i = int(np.argmax(platform_speed))
        speed = float(platform_speed[i])
        text = f"car speed at t = 0: {speed:.4g} m/s (platform {i}); limit {car.max_speed:g} m/s"
        items.append(("car_speed", speed, car.max_speed, speed <= car.max_speed, text))
        up = float(np.max(np.abs(accel[n:, 2])))
        text = (
            f"car vertical command at t = 0: {up:.4g} m/s^2; a car holds its height (not "
            "followed: reported per run as vertical_not_followed_s)"
        )
        items.append(("car_vertical", up, None, True, text))
    return items
