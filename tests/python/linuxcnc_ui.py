#!/usr/bin/python3
"""A headless LinuxCNC UI ([DISPLAY]DISPLAY) for tests/python/test_linuxcnc.py, in the manner
of LinuxCNC's own tests: it homes, runs the workspace tour sampling the joints (while it
moves, every few ms; and standing on the path, at feed holds every 0.25 s), moves to each
of the tour's targets by MDI (at-rest samples), runs a program that leaves the workspace, and
checks that LinuxCNC still moves afterwards. Everything it sees goes to the JSON file named by
PDCAL_UI_OUT; it always exits 0 so that LinuxCNC shuts down cleanly (the test judges).

For a described mechanism (tests/python/test_linuxcnc_described.py): PDCAL_UI_AXES (the
configuration's axis letters, default XYZAB) and PDCAL_UI_JOINTS (default 5); without
PDCAL_UI_BAD it stops after the targets at rest, and the tour is run without sampling.

Runs under the system python3 (LinuxCNC's `linuxcnc` module), not the project's venv."""
import json
import os
import sys
import time
import traceback

import linuxcnc

OUT = os.environ["PDCAL_UI_OUT"]
TOUR = os.environ["PDCAL_UI_TOUR"]
BAD = os.environ.get("PDCAL_UI_BAD", "")
TARGETS = json.loads(os.environ["PDCAL_UI_TARGETS"])  # the tour's targets, X Y Z A B
AXES = os.environ.get("PDCAL_UI_AXES", "XYZAB")
NJ = int(os.environ.get("PDCAL_UI_JOINTS", "5"))
AXIS_INDEX = {a: i for i, a in enumerate("XYZABCUVW")}
res = {"samples": [], "paused": [], "rest": [], "errors": [], "ok": False}


def save():
    tmp = OUT + ".tmp"
    with open(tmp, "w") as f:
        json.dump(res, f)
    os.replace(tmp, OUT)


def wait_for_startup(s, timeout=30.0):
    t0 = time.time()
    while time.time() - t0 < timeout:
        s.poll()
        if s.cycle_time > 0 and s.linear_units > 0 and s.task_state == linuxcnc.STATE_ESTOP and \
                s.interp_state == linuxcnc.INTERP_IDLE and s.state == linuxcnc.RCS_DONE:
            return
        time.sleep(0.1)
    raise RuntimeError("LinuxCNC did not start in %.0f s" % timeout)


def drain(e):
    while True:
        m = e.poll()
        if not m:
            return
        res["errors"].append([m[0], m[1]])


def snapshot(s):
    s.poll()
    return {"joints": list(s.joint_actual_position[:NJ]),
            "actual": [s.actual_position[AXIS_INDEX[a]] for a in AXES],
            "commanded": [s.position[AXIS_INDEX[a]] for a in AXES]}


def move(t):
    return "G1 " + " ".join("%s%.9f" % (a, v) for a, v in zip(AXES, t)) + " F2400"


def paused_sample(c, s):
    """Feed hold, wait until the tool stands still on the path, sample twice (the same:
    a consistent status), resume."""
    c.auto(linuxcnc.AUTO_PAUSE)
    t0 = time.time()
    while time.time() - t0 < 3:
        s.poll()
        if s.paused and s.current_vel == 0:
            break
        time.sleep(0.005)
    time.sleep(0.02)
    a = snapshot(s)
    time.sleep(0.01)
    b = snapshot(s)
    # standing still: the same joints (the forward solution may move in its last bits, as it
    # is seeded with its previous result each cycle)
    still = a["joints"] == b["joints"] and max(abs(x - y) for x, y in zip(a["actual"], b["actual"])) < 1e-9
    if still and s.paused and s.current_vel == 0:
        res["paused"].append(a)
    else:
        res.setdefault("paused_rejected", 0)
        res["paused_rejected"] += 1
    c.auto(linuxcnc.AUTO_RESUME)


def run_program(c, s, e, path, timeout, sample=False):
    c.mode(linuxcnc.MODE_AUTO)
    c.wait_complete()
    c.program_open(path)
    c.auto(linuxcnc.AUTO_RUN, 0)
    t0 = time.time()
    started = False
    next_pause = time.time() + 0.3
    while time.time() - t0 < timeout:
        s.poll()
        if s.interp_state != linuxcnc.INTERP_IDLE:
            started = True
        if sample and s.interp_state != linuxcnc.INTERP_IDLE:
            res["samples"].append(snapshot(s))
            if time.time() > next_pause and s.current_vel > 0:
                paused_sample(c, s)
                next_pause = time.time() + 0.25
        drain(e)
        if (started or time.time() - t0 > 2) and s.interp_state == linuxcnc.INTERP_IDLE:
            break
        time.sleep(0.004)
    else:
        raise RuntimeError("%s did not finish in %.0f s" % (path, timeout))
    time.sleep(0.2)
    drain(e)


def main():
    c, s, e = linuxcnc.command(), linuxcnc.stat(), linuxcnc.error_channel()
    wait_for_startup(s)
    c.state(linuxcnc.STATE_ESTOP_RESET)
    c.wait_complete()
    c.state(linuxcnc.STATE_ON)
    c.wait_complete()
    c.mode(linuxcnc.MODE_MANUAL)
    c.wait_complete()
    c.home(-1)
    c.wait_complete()
    t0 = time.time()
    while time.time() - t0 < 20:
        s.poll()
        if all(s.homed[:NJ]):
            break
        time.sleep(0.05)
    else:
        raise RuntimeError("homing did not finish: homed = %s" % (list(s.homed[:NJ]),))
    time.sleep(0.2)
    res["home"] = snapshot(s)
    drain(e)

    # the tour, sampled while it runs
    run_program(c, s, e, TOUR, 180, sample=bool(BAD))
    res["tour_errors"] = list(res["errors"])

    # each target at rest, by MDI
    c.mode(linuxcnc.MODE_MDI)
    c.wait_complete()
    for t in TARGETS:
        c.mdi(move(t))
        c.wait_complete(60)
        time.sleep(0.05)
        snap = snapshot(s)
        snap["target"] = t
        res["rest"].append(snap)
    drain(e)
    n_before = len(res["errors"])
    if not BAD:
        res["ok"] = True
        return

    # a program that leaves the workspace: motion refuses the move, the program stops
    run_program(c, s, e, BAD, 60)
    res["bad_errors"] = res["errors"][n_before:]
    s.poll()
    res["after_bad"] = {"task_state": s.task_state, "interp_state": s.interp_state, "line": s.current_line,
                        "actual": list(s.actual_position[:5])}

    # optionally (a configuration with a wider X axis): a move beyond an actuator's stroke,
    # which only the kinematics module can refuse
    unreach = os.environ.get("PDCAL_UI_UNREACH")
    if unreach:
        n_before = len(res["errors"])
        run_program(c, s, e, unreach, 60)
        res["unreach_errors"] = res["errors"][n_before:]
        s.poll()
        res["after_unreach"] = {"task_state": s.task_state, "interp_state": s.interp_state,
                                "joints": list(s.joint_actual_position[:5]), "actual": list(s.actual_position[:5])}

    # LinuxCNC keeps running: one more move works
    c.mode(linuxcnc.MODE_MDI)
    c.wait_complete()
    t = TARGETS[1]
    c.mdi(move(t))
    c.wait_complete(60)
    time.sleep(0.05)
    snap = snapshot(s)
    snap["target"] = t
    s.poll()
    snap["task_state"] = s.task_state
    res["after_recovery"] = snap
    drain(e)
    res["ok"] = True


try:
    main()
except Exception:
    res["exception"] = traceback.format_exc()
finally:
    save()
    sys.exit(0)
