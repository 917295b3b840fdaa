"""The bake runs with the GIL released; progress comes from the calling thread at most ~10
times a second; Ctrl-C (SIGINT) stops a long bake within a second; results do not depend on
the thread count."""

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import obscura


def terrain(n):
    """An n × n bumpy height field: a mesh whose ray bakes take long enough to watch."""
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    z = 0.08 * np.sin(17 * x) * np.cos(13 * y)
    v = np.stack([x, y, z], -1).reshape(-1, 3)
    i = np.arange(n * n).reshape(n, n)
    a, b, c, d = i[:-1, :-1], i[:-1, 1:], i[1:, 1:], i[1:, :-1]
    f = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                        np.stack([a, c, d], -1).reshape(-1, 3)])
    return v, f.astype(np.uint32)


def timed_bake(**kw):
    t = time.perf_counter()
    values = obscura.bake(*terrain(120), method="rays", range="inf", **kw)
    return values, time.perf_counter() - t


def test_another_python_thread_runs_while_a_bake_is_in_progress():
    stamps, stop = [], threading.Event()

    def tick():
        while not stop.is_set():
            stamps.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=tick)
    t.start()
    time.sleep(0.05)
    start = time.perf_counter()
    _, seconds = timed_bake(rays=1024)
    end = time.perf_counter()
    stop.set()
    t.join()
    during = [s for s in stamps if start <= s <= end]
    assert seconds > 0.5, f"the bake took {seconds:.2f} s, too short to tell"
    gaps = np.diff([start, *during, end])
    # Holding the GIL for the bake would leave one gap as long as the bake.
    assert gaps.max() < 0.25, f"the other thread stalled {gaps.max():.2f} s of {seconds:.2f} s"


def test_progress_is_called_from_the_calling_thread_about_ten_times_a_second():
    calls = []
    me = threading.get_ident()
    values, seconds = timed_bake(
        rays=256, progress=lambda d, n: calls.append((time.perf_counter(), d, n,
                                                      threading.get_ident())))
    assert len(calls) >= 2, calls
    assert all(c[3] == me for c in calls)
    done = [c[1] for c in calls]
    assert done == sorted(done) and done[-1] == calls[-1][2], "ends at done == total"
    assert len(calls) <= seconds * 11 + 2, f"{len(calls)} calls in {seconds:.2f} s"
    # Every POLL (0.1 s), but for the final report when the bake ends.
    assert np.diff([c[0] for c in calls[:-1]]).min() > 0.05
    assert values.tobytes() == timed_bake(rays=256)[0].tobytes()


def test_an_exception_in_progress_stops_the_bake_and_is_raised():
    class Stop(Exception):
        pass

    def progress(done, total):
        raise Stop(f"{done}/{total}")

    t = time.perf_counter()
    with pytest.raises(Stop):
        obscura.bake(*terrain(120), method="rays", rays=4096, range="inf", progress=progress)
    assert time.perf_counter() - t < 3.0


def test_ctrl_c_stops_a_long_bake_within_a_second(tmp_path):
    script = tmp_path / "long_bake.py"
    script.write_text(textwrap.dedent(f"""
        import signal, sys, time
        # Python's own Ctrl-C handler, whatever SIGINT disposition this process inherited (once
        # in CI this bake ran to the end as if SIGINT had been ignored; the inherited handler is
        # printed with the result so that a failure says which it was).
        inherited = signal.getsignal(signal.SIGINT)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {{signal.SIGINT}})
        sys.path.insert(0, {os.path.dirname(__file__)!r})
        import obscura
        from test_threads import terrain
        v, f = terrain(200)
        print("baking", flush=True)
        t = time.perf_counter()
        try:
            obscura.bake(v, f, method="rays", rays=4096, range="inf")
            print("finished", time.perf_counter() - t, "inherited", inherited, flush=True)
        except KeyboardInterrupt:
            print("interrupted", time.perf_counter(), flush=True)
            sys.exit(42)
    """))
    p = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "baking"
    time.sleep(1.0)
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=30)
    assert p.returncode == 42, out
    word, caught = out.split()
    assert word == "interrupted"
    # perf_counter is the system's monotonic clock on Linux: comparable across processes.
    waited = float(caught) - sent
    assert 0 < waited < 1.0, f"KeyboardInterrupt {waited:.2f} s after SIGINT"


def test_results_do_not_depend_on_the_thread_count():
    v, f = terrain(60)
    for kw in ({}, {"method": "rays"}, {"preset": "accurate"}):
        one = obscura.bake(v, f, threads=1, **kw)
        two = obscura.bake(v, f, threads=2, **kw)
        assert one.tobytes() == two.tobytes(), kw
        _, report = obscura.bake(v, f, threads=1, return_report=True, **kw)
        assert report["threads"] == 1
