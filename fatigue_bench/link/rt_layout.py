"""The arrays the host's real-time loop shares with the interpreter, declared once.

``CFG`` is what the loop is given when a session starts (its session, its period, the
profile's safety limits). ``BOX`` is the mailbox both sides write while it runs: the
interpreter posts jobs (a cycle's rows, a homing move) and a mode for the time between
them; the loop reports where it is, what it counted and why it stopped.
"""

from __future__ import annotations

from ..drive.limits import STOP_FOLLOWING, STOP_LOAD, STOP_POSITION, STOP_PRESSURE  # noqa: F401
from ..spec.layout import Field, Layout

CFG = Layout(
    "link_loop_config",
    1,
    [
        Field("session", "the session id the device gave"),
        Field("period_ns", "the sample period T (ns)"),
        Field("timeout_ns", "no frame of the session for this long: the link is lost (ns)"),
        Field("position_min", "safety window, low end (m)"),
        Field("position_max", "safety window, high end (m)"),
        Field("max_pressure", "largest chamber pressure (Pa)"),
        Field("max_load", "largest load (N)"),
        Field("max_following", "largest following error under position control (m)"),
        Field("max_lost_fraction", "largest share of the last 100 frames missing"),
        Field("arm_frames", "enabling commands within which the device must report enabled"),
        Field("ack_frames", "frames within which the device must acknowledge a stop"),
        Field("jump_slack", "sample numbers a frame may run ahead of the elapsed time"),
    ],
)
LC = CFG.index

# what the interpreter asks for between jobs
IDLE, REST, QUIT = 0.0, 1.0, 2.0
# why the loop stopped (BOX.stop): a safety limit (drive/limits.py's codes 1-4), or
RUNNING = 0
STOP_LOST, STOP_DEVICE, STOP_NOT_ARMED, STOP_LINK_LOST, STOP_ASKED = range(5, 10)

BOX = Layout(
    "link_loop_mailbox",
    1,
    [
        # written by the interpreter
        Field("mode", "between jobs: IDLE (disable commands), REST (hold the rest row), QUIT"),
        Field("job", "the id of the last job posted"),
        Field("job_n", "its rows"),
        # written by the loop
        Field("done_job", "the id of the last job finished (or stopped)"),
        Field("job_k", "samples of the current job run"),
        Field("stop", "why the loop stopped (0: it runs)"),
        Field("stop_k", "the job's sample at the stop (-1: between jobs)"),
        Field("stop_value", "the value that broke the limit"),
        Field("stop_status", "the device's status bits at the stop"),
        Field("stop_ack", "periods until the device acknowledged the stop (-1: it did not)"),
        Field("stopped", "1 once the loop has returned"),
        Field("seq", "the last sample number received"),
        Field("y", "the last sensed position (m)"),
        Field("status", "the last status bits"),
        Field("frames", "frames of the session received"),
        # the current job's counts
        Field("foreign", "datagrams that are not frames of the session"),
        Field("duplicates", "frames already received, or older than the window"),
        Field("reordered", "frames that came after a later one (not answered)"),
        Field("lost", "sample numbers never received"),
        Field("late_start", "the device's late-command count when the job started"),
        Field("late_end", "... when it ended"),
        Field("ignored_start", "the device's count of datagrams it ignored, at the start"),
        Field("ignored_end", "... at the end"),
    ],
)
LB = BOX.index

# --- the host's supervision of a device-executed session (link/sup_loop.py) ----------
SUP_CFG = Layout(
    "supervisor_config",
    1,
    [
        Field("session", "the session id the device gave"),
        Field("timeout_ns", "no frame of the session for this long: the link is lost (ns)"),
        Field("beat_ns", "the heartbeat's period (ns)"),
        Field("ask_again_ns", "a missing telemetry frame is asked for again after this long"),
        Field("pet_timeout_ns", "the run has not looked in for this long: stop the bench (ns)"),
    ],
)
SC = SUP_CFG.index

SUP_BOX = Layout(
    "supervisor_mailbox",
    1,
    [
        # written by the interpreter
        Field("quit", "1: return"),
        Field("run_id", "the job the heartbeat names (0: none, a disable)"),
        Field("stopping", "1: the heartbeat is the emergency stop from now on"),
        Field("beat_now", "1: send the heartbeat at once (the loop clears it)"),
        Field("pet_ns", "when the run last looked in (CLOCK_MONOTONIC, ns)"),
        Field("cursor", "the next sample the run takes (the slots before it are free)"),
        # written by the loop
        Field("top", "one past the newest telemetry sample received"),
        Field("beats", "heartbeats sent (the counter of the last one)"),
        Field("last_rx_ns", "when the last frame of the session came (ns)"),
        Field("lost_ms", "the device has been silent this long (ms; 0: it is not)"),
        Field("forgotten", "1: a frame the device no longer keeps is missing"),
        Field("overflow", "1: the run fell further behind than the slots hold"),
        Field("hung", "1: the run stopped looking in, and the loop stopped the bench"),
        Field("late", "the device's count of late commands (its overruns)"),
        Field("ignored", "the device's count of datagrams it did not follow"),
        Field("status", "the status of the newest sample"),
        Field("has_y0", "1 once the first telemetry came"),
        Field("y0", "the first sample's position (m)"),
        Field("stop_from", "the newest sample known when the emergency stop was first said"),
        Field("ack_k", "the first sample in the safe state with the stop bit (-1: none yet)"),
        Field("ready_state", "the last JOB_READY: its state"),
        Field("ready_detail", "... its detail"),
        Field("ready_job", "... the job it answers (written last)"),
        Field("foreign", "datagrams that are not frames of the session"),
        Field("duplicates", "telemetry frames already received"),
        Field("reordered", "telemetry frames that came after a later one"),
        Field("lost", "telemetry frames the device no longer keeps"),
    ],
)
SB = SUP_BOX.index
