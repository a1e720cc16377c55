"""Resuming an interrupted simulate or detect run (issue 13, item 5; sim/core/journal.h):
SIGTERM or kill -9 part-way leaves OUTPUT.resume, the journal of the finished pulses;
`simulate --resume` and `detect --resume` continue from it to an output byte-identical to an
uninterrupted run's, also when the journal's tail is torn or a frame damaged; a journal of
another scene is refused by --resume and replaced without it; and `photongate run` continues
its interrupted stage by itself.

Run by ctest with PHOTONGATE_BINARY set:
  PHOTONGATE_BINARY=build/release/apps/photongate /usr/bin/python3 tests/python/test_resume.py -v
"""
import filecmp
import os
import re
import signal
import subprocess
import tempfile
import time
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BINARY = os.environ.get("PHOTONGATE_BINARY", os.path.join(ROOT, "build", "release", "apps", "photongate"))
SCENE = os.path.join(ROOT, "examples", "flat_plane", "scene.json")
# 12 000 pulses of an 8×8 focal plane: about 1.5 s on two cores, ~95 MB of cube.
PULSES = 12000
SETS = ["--set", f"tasks[0].pulses={PULSES}",
        "--set", "instrument.receiver.focal_plane.rows=8",
        "--set", "instrument.receiver.focal_plane.cols=8"]


def default_signals():
    """In the child before exec: SIGINT and SIGTERM at their defaults (a background CI shell
    starts its children with SIGINT ignored, and photongate keeps an inherited ignore)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def simulate(cube, *extra):
    return subprocess.run([BINARY, "simulate", SCENE, "-o", cube, *SETS, *extra],
                          capture_output=True, text=True, timeout=600)


def stop_part_way(args, journal, sig, min_bytes=10 << 20, timeout_s=300):
    """Starts photongate ARGS and sends `sig` once `journal` holds `min_bytes`; returns stderr
    and the exit status."""
    proc = subprocess.Popen([BINARY, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=default_signals)
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if os.path.exists(journal) and os.path.getsize(journal) >= min_bytes:
            proc.send_signal(sig)
            break
        if proc.poll() is not None:
            raise AssertionError(f"the run ended ({proc.returncode}) before its journal reached "
                                 f"{min_bytes} bytes: {proc.stderr.read()[-2000:]}")
        time.sleep(0.02)
    else:
        proc.kill()
        raise AssertionError(f"{journal} did not reach {min_bytes} bytes in {timeout_s} s")
    _, err = proc.communicate(timeout=120)
    return err, proc.returncode


def frame_at(journal, offset):
    """Index of the pulse frame holding byte `offset` of a journal (layout: resume_journal.h)."""
    with open(journal, "rb") as f:
        data = f.read()
    at = 8  # "PGJRNL01"
    assert data[:8] == b"PGJRNL01" and data[at:at + 8] == b"PGJHEAD1"
    at += 20 + int.from_bytes(data[at + 8:at + 16], "little")
    k = 0
    while at < len(data):
        assert data[at:at + 8] == b"PGPULSE2", f"no frame at {at}"
        end = at + 20 + int.from_bytes(data[at + 8:at + 16], "little")
        if at <= offset < end:
            return k
        at, k = end, k + 1
    raise AssertionError(f"offset {offset} is past the last frame")


def cut_journal(journal, keep):
    """Cuts a journal after keep(n) of its n frames; returns how many it keeps."""
    with open(journal, "rb") as f:
        data = f.read()
    ends = []
    at = 8 + 20 + int.from_bytes(data[16:24], "little")  # magic, header frame
    while at + 20 <= len(data):
        end = at + 20 + int.from_bytes(data[at + 8:at + 16], "little")
        if end > len(data):
            break
        ends.append(end)
        at = end
    k = keep(len(ends))
    assert 0 < k <= len(ends), (k, len(ends))
    os.truncate(journal, ends[k - 1])
    return k


def resumed_count(log):
    m = re.search(r"continuing after the (\d+) finished pulse", log)
    return int(m.group(1)) if m else None


class Resume(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="photongate_resume_")
        cls.ref = os.path.join(cls.tmp.name, "reference.h5")
        r = simulate(cls.ref, "-q", "--no-journal")
        if r.returncode != 0:
            raise AssertionError(r.stderr[-2000:])

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def setUp(self):
        self.dir = tempfile.mkdtemp(dir=self.tmp.name)
        self.cube = os.path.join(self.dir, "cube.h5")
        self.journal = self.cube + ".resume"

    def resume_and_compare(self, *extra):
        r = simulate(self.cube, "--resume", *extra)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        n = resumed_count(r.stderr)
        self.assertIsNotNone(n, r.stderr[-2000:])
        self.assertGreater(n, 0)
        self.assertLess(n, PULSES)
        self.assertTrue(filecmp.cmp(self.cube, self.ref, shallow=False),
                        "the resumed cube differs from the uninterrupted one")
        self.assertFalse(os.path.exists(self.journal), "the journal outlived the complete cube")
        self.assertFalse(os.path.exists(self.cube + ".partial"))
        return n

    def test_sigterm_keeps_the_finished_pulses_and_resume_is_byte_identical(self):
        err, rc = stop_part_way(["simulate", SCENE, "-o", self.cube, *SETS, "-q"], self.journal,
                                signal.SIGTERM)
        self.assertEqual(rc, -signal.SIGTERM, err[-2000:])
        self.assertIn("the finished pulses are kept in " + self.journal, err)
        self.assertFalse(os.path.exists(self.cube), "an interrupted run left a cube")
        self.assertFalse(os.path.exists(self.cube + ".partial"), "an interrupted run left its partial")
        self.assertTrue(os.path.exists(self.journal))
        # Without --resume the journal is not thrown away: a usage error naming it.
        r = simulate(self.cube, "-q")
        self.assertEqual(r.returncode, 1, r.stderr[-2000:])
        self.assertIn(self.journal + " holds the finished pulses", r.stderr)
        # Resumed on one thread where it ran on two: the same bytes.
        self.resume_and_compare("--threads", "1")

    def test_kill9_then_a_torn_journal_tail_resumes_byte_identical(self):
        err, rc = stop_part_way(["simulate", SCENE, "-o", self.cube, *SETS, "-q"], self.journal,
                                signal.SIGKILL)
        self.assertEqual(rc, -signal.SIGKILL, err[-2000:])
        # What a writer killed mid-write (or a disk losing its last block) leaves: the last frame
        # cut short, then bytes that look like the start of another.
        size = os.path.getsize(self.journal)
        os.truncate(self.journal, size - 777)
        with open(self.journal, "ab") as f:
            f.write(b"PGPULSE2" + b"\xff" * 64)
        self.resume_and_compare()

    def test_a_damaged_frame_is_where_the_journal_ends(self):
        err, rc = stop_part_way(["simulate", SCENE, "-o", self.cube, *SETS, "-q"], self.journal,
                                signal.SIGTERM)
        self.assertEqual(rc, -signal.SIGTERM, err[-2000:])
        # One flipped byte in the middle (a CRC mismatch): the pulses before its frame are kept,
        # that one and every later one simulated again.
        middle = os.path.getsize(self.journal) // 2
        damaged = frame_at(self.journal, middle)
        with open(self.journal, "r+b") as f:
            f.seek(middle)
            b = f.read(1)
            f.seek(middle)
            f.write(bytes([b[0] ^ 0x5A]))
        self.assertEqual(self.resume_and_compare(), damaged)

    def test_resume_of_another_scene_is_refused_and_overwrite_starts_over(self):
        err, rc = stop_part_way(["simulate", SCENE, "-o", self.cube, *SETS, "-q"], self.journal,
                                signal.SIGTERM)
        self.assertEqual(rc, -signal.SIGTERM, err[-2000:])
        other = ["--set", "simulation.seed=99"]
        r = simulate(self.cube, "--resume", *other)
        self.assertEqual(r.returncode, 2, r.stderr[-2000:])
        self.assertIn(self.journal, r.stderr)
        self.assertIn("of other inputs", r.stderr)
        self.assertFalse(os.path.exists(self.cube))
        self.assertTrue(os.path.exists(self.journal), "a refused --resume removed the journal")
        r = simulate(self.cube, "-q", "--overwrite", *other)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        self.assertFalse(os.path.exists(self.journal))
        self.assertFalse(filecmp.cmp(self.cube, self.ref, shallow=False))

    def test_resume_without_a_journal_starts_from_pulse_zero(self):
        r = simulate(self.cube, "--resume", "-q")
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        self.assertTrue(filecmp.cmp(self.cube, self.ref, shallow=False))

    def test_resume_and_no_journal_together_are_a_usage_error(self):
        r = simulate(self.cube, "--resume", "--no-journal")
        self.assertEqual(r.returncode, 1, r.stderr[-2000:])
        self.assertIn("--no-journal", r.stderr)

    def detect_case(self, detector, sets, sig, cube=None, keep=None):
        """detect of `cube` (the reference cube) stopped by `sig`, then --resume: the detections
        file an uninterrupted detect writes. keep(n): how many of the journal's n frames to
        keep before resuming (default all)."""
        det = os.path.join(ROOT, "examples", "detectors", detector)
        ref = os.path.join(self.dir, "reference_detections.h5")
        args = ["detect", cube or self.ref, "--detector", det, *sets]
        r = subprocess.run([BINARY, *args, "-o", ref, "-q", "--no-journal"], capture_output=True,
                           text=True, timeout=600)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        out = os.path.join(self.dir, "detections.h5")
        err, rc = stop_part_way([*args, "-o", out, "-q"], out + ".resume", sig, min_bytes=2 << 20)
        self.assertEqual(rc, -sig, err[-2000:])
        self.assertFalse(os.path.exists(out))
        kept = cut_journal(out + ".resume", keep) if keep else None
        r = subprocess.run([BINARY, *args, "-o", out, "--resume"], capture_output=True, text=True,
                           timeout=600)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        self.assertGreater(resumed_count(r.stderr) or 0, 0, r.stderr[-2000:])
        if kept is not None:
            self.assertEqual(resumed_count(r.stderr), kept)
        self.assertTrue(filecmp.cmp(out, ref, shallow=False),
                        "the resumed detections differ from the uninterrupted ones")
        self.assertFalse(os.path.exists(out + ".resume"))

    def test_detect_geiger_with_accumulated_histograms_resumes_byte_identical(self):
        # Histograms of 7 pulses, the journal cut 3 pulses into a group: the replay rebuilds that
        # group's partial sum from the journal's detections.
        self.detect_case("gmapd_32x32.json", ["--set", "accumulate_pulses=7"], signal.SIGTERM,
                         keep=lambda n: 7 * ((n - 3) // 7) + 3)

    def test_detect_linear_with_waveforms_resumes_byte_identical_after_kill9(self):
        # Every pixel's waveform is written: 1500 pulses are enough (a cube of its own).
        cube = os.path.join(self.dir, "short.h5")
        r = subprocess.run([BINARY, "simulate", SCENE, "-o", cube, *SETS, "--set", "tasks[0].pulses=1500",
                            "-q", "--no-journal"], capture_output=True, text=True, timeout=600)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        self.detect_case("linear_waveform.json", ["--set", "waveform_output=true"], signal.SIGKILL,
                         cube)

    def test_run_continues_its_interrupted_stages_to_the_uninterrupted_bytes(self):
        pipeline = os.path.join(ROOT, "examples", "study", "pipeline.json")
        sets = ["--set", "scene.instrument.source.prf_hz=1000", "-q"]
        ref = os.path.join(self.dir, "run_ref")
        r = subprocess.run([BINARY, "run", pipeline, "-o", ref, *sets], capture_output=True,
                           text=True, timeout=600)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        out = os.path.join(self.dir, "run")
        args = ["run", pipeline, "-o", out, *sets]
        # Stopped in its simulate stage, then in its detect stage; the third run completes.
        for stage, journal in (("simulate", "cube.h5.resume"), ("detect", "detections.h5.resume")):
            journal = os.path.join(out, journal)
            err, rc = stop_part_way(args, journal, signal.SIGTERM, min_bytes=1 << 20)
            self.assertEqual(rc, -signal.SIGTERM, f"{stage}: {err[-2000:]}")
            self.assertTrue(os.path.exists(journal), stage)
        r = subprocess.run([BINARY, *args[:-1]], capture_output=True, text=True, timeout=600)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        self.assertGreater(resumed_count(r.stderr) or 0, 0, r.stderr[-3000:])
        for f in ("cube.h5", "detections.h5", "points.las", "dem.tif"):
            self.assertTrue(filecmp.cmp(os.path.join(out, f), os.path.join(ref, f), shallow=False),
                            f"{f} of the interrupted run differs from the uninterrupted one's")
        self.assertFalse(os.path.exists(os.path.join(out, "cube.h5.resume")))
        self.assertFalse(os.path.exists(os.path.join(out, "detections.h5.resume")))

if __name__ == "__main__":
    unittest.main()
