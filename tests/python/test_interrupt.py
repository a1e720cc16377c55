"""An interrupted photongate (SIGINT as from Ctrl-C, SIGTERM as from kill or a batch scheduler)
removes the partial files it was writing and dies by the signal: no output that looks complete,
no .partial litter, and the shell sees the signal (sim/core/interrupt.h).

Run by ctest with PHOTONGATE_BINARY set:
  PHOTONGATE_BINARY=build/release/apps/photongate /usr/bin/python3 tests/python/test_interrupt.py -v
"""
import glob
import os
import signal
import subprocess
import tempfile
import time
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BINARY = os.environ.get("PHOTONGATE_BINARY", os.path.join(ROOT, "build", "release", "apps", "photongate"))


def default_signals():
    """In the child before exec: SIGINT and SIGTERM at their defaults, as from a terminal (a
    background shell job, such as a CI run started with &, inherits SIGINT ignored, and
    photongate keeps an inherited ignore)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def interrupt_when(proc, pattern, sig, timeout_s=120):
    """Sends `sig` to `proc` once a file matching `pattern` exists; the glob's matches then."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        found = glob.glob(pattern)
        if found:
            time.sleep(0.3)  # well into the writing
            proc.send_signal(sig)
            return found
        if proc.poll() is not None:
            raise AssertionError(f"the process ended ({proc.returncode}) before {pattern} appeared: "
                                 f"{proc.stderr.read()[-2000:]}")
        time.sleep(0.05)
    proc.kill()
    raise AssertionError(f"{pattern} did not appear within {timeout_s} s")


class Interrupt(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="photongate_interrupt_")
        self.dir = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def check_interrupted(self, proc, sig, leftovers_glob, outputs):
        try:
            _, err = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise AssertionError("the process did not end after the signal")
        self.assertEqual(proc.returncode, -sig, err[-2000:])
        self.assertIn("interrupted by " + signal.Signals(sig).name, err)
        self.assertRegex(err, r"removed [1-9]\d* partial file")
        self.assertEqual(glob.glob(leftovers_glob), [], "partial files left behind")
        for o in outputs:
            self.assertFalse(os.path.exists(o), f"{o} exists after the interrupt")

    def test_sigint_during_simulate_removes_the_partial_cube(self):
        cube = os.path.join(self.dir, "cube.h5")
        proc = subprocess.Popen([BINARY, "simulate", os.path.join(ROOT, "examples", "flat_plane", "scene.json"),
                                 "-o", cube, "--set", "tasks[0].pulses=200000", "-q"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                preexec_fn=default_signals)
        interrupt_when(proc, cube + ".partial", signal.SIGINT)
        self.check_interrupted(proc, signal.SIGINT, os.path.join(self.dir, "*.partial"), [cube])

    def test_sigterm_during_a_pipeline_run_removes_its_partial_files(self):
        out = os.path.join(self.dir, "run")
        proc = subprocess.Popen([BINARY, "run", os.path.join(ROOT, "examples", "study", "pipeline.json"), "-o", out,
                                 "--set", "scene.instrument.source.prf_hz=20000", "-q"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                preexec_fn=default_signals)
        interrupt_when(proc, os.path.join(out, "cube.h5.partial"), signal.SIGTERM)
        self.check_interrupted(proc, signal.SIGTERM, os.path.join(out, "**", "*.partial"),
                               [os.path.join(out, "cube.h5"), os.path.join(out, "report.html")])

    def test_an_inherited_ignore_is_kept(self):
        # nohup: SIGHUP ignored from the start stays ignored; SIGTERM still ends the run cleanly.
        def nohup():
            default_signals()
            signal.signal(signal.SIGHUP, signal.SIG_IGN)
        cube = os.path.join(self.dir, "cube.h5")
        proc = subprocess.Popen([BINARY, "simulate", os.path.join(ROOT, "examples", "flat_plane", "scene.json"),
                                 "-o", cube, "--set", "tasks[0].pulses=200000", "-q"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=nohup)
        interrupt_when(proc, cube + ".partial", signal.SIGHUP)
        time.sleep(1.0)
        self.assertIsNone(proc.poll(), "SIGHUP ended a run that was started ignoring it")
        proc.send_signal(signal.SIGTERM)
        self.check_interrupted(proc, signal.SIGTERM, os.path.join(self.dir, "*.partial"), [cube])


if __name__ == "__main__":
    unittest.main()
