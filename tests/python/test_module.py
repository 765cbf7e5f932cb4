"""The Python module `surfsup` (python/surfsup_module.cpp), run by ctest (tests/python/CMakeLists.txt).

Environment: PYTHONPATH has the built module; SURFSUP_EXE the CLI, SURFSUP_TINY_MODEL a tiny
random model (tests/design/write_tiny_model.cpp), SURFSUP_PROBLEM the tiny design problem (its
[model] checkpoint, a dummy name, is set here to SURFSUP_TINY_MODEL), SURFSUP_WORK a scratch folder.
"""
import os
import re
import shutil
import subprocess
import threading
import time
import unittest

import numpy as np

import surfsup

EXE = os.environ["SURFSUP_EXE"]
MODEL = os.environ["SURFSUP_TINY_MODEL"]
WORK = os.environ["SURFSUP_WORK"]
with open(os.environ["SURFSUP_PROBLEM"]) as f:
    TEXT = f.read().replace("unused-the-test-passes-the-model", MODEL)


def write(name, text):
    path = os.path.join(WORK, name)
    with open(path, "w") as f:
        f.write(text)
    return path


class ModuleTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        shutil.rmtree(WORK, ignore_errors=True)
        os.makedirs(WORK)
        cls.problem_file = write("problem.toml", TEXT)
        cls.model = surfsup.Model(MODEL)

    def test_help_reads_well(self):
        self.assertIn("Load a design problem", surfsup.__doc__)
        self.assertTrue(surfsup.__version__)
        for name in ("evaluate", "optimize", "export_mesh", "surface_toml", "design"):
            self.assertTrue(getattr(surfsup.Problem, name).__doc__, name)

    def test_evaluate_matches_the_cli_history_bit_for_bit(self):
        out = os.path.join(WORK, "cli_run")
        subprocess.run([EXE, "design", self.problem_file, "-o", out], check=True, capture_output=True,
                       env=dict(os.environ, OMP_NUM_THREADS="1"))
        h = surfsup.read_history(os.path.join(out, "history.h5"))
        self.assertGreaterEqual(len(h["J"]), 2)
        p = surfsup.Problem(self.problem_file, model=self.model)
        for k in range(len(h["J"])):
            if not h["gradient"][k] or h["status"][k] != "ok":
                continue
            J, grad = p.evaluate(h["theta"][k])
            self.assertEqual(J, h["J"][k], k)  # the same bits
            np.testing.assert_array_equal(grad, h["grad"][k])

    def test_problem_from_string_and_its_parameters(self):
        p = surfsup.Problem.from_string(TEXT, "tiny", self.model)
        self.assertEqual(p.dim, 2)
        self.assertEqual([q["name"] for q in p.parameters], ["r1", "r2"])
        np.testing.assert_array_equal(p.design, [q["start"] for q in p.parameters])
        J, none = p.evaluate(gradient=False)
        self.assertIsNone(none)
        self.assertTrue(np.isfinite(J))

    def test_errors_are_exceptions_with_the_cli_message(self):
        bad = write("bad.toml", TEXT.replace("[objective]", "[objective]\nno_such_key = 1"))
        cli = subprocess.run([EXE, "design", bad], capture_output=True, text=True)
        self.assertEqual(cli.returncode, 1)
        cli_message = re.search(r"^error: (.*)$", cli.stderr, re.M).group(1)
        with self.assertRaises(surfsup.Error) as e:
            surfsup.Problem(bad, model=self.model)
        self.assertEqual(str(e.exception), cli_message)
        self.assertIn("unknown key 'no_such_key'", cli_message)
        self.assertTrue(issubclass(surfsup.Error, ValueError))
        with self.assertRaises(surfsup.Error):
            surfsup.Model(os.path.join(WORK, "missing.h5"))
        p = surfsup.Problem.from_string(TEXT, "tiny", self.model)
        with self.assertRaises(surfsup.Error):
            p.design = np.array([0.05, 0.04])  # r1 - r2 >= 0.02 and r1 >= 0.06 violated
        with self.assertRaises(surfsup.Error):
            p.evaluate(np.array([0.1]))  # wrong length

    def test_a_stop_from_the_callback_stops_with_outputs_written(self):
        p = surfsup.Problem.from_string(TEXT, "tiny", self.model)
        seen = []
        out = os.path.join(WORK, "stopped")
        r = p.optimize(out, progress=lambda k, J, theta: (seen.append((k, J, theta.copy())), k < 1)[1])
        self.assertEqual(r["status"], "stopped")
        self.assertEqual(len(seen), 2)
        self.assertTrue(os.path.exists(os.path.join(out, "history.h5")))
        self.assertEqual(len(surfsup.read_history(os.path.join(out, "history.h5"))["J"]), 2)
        np.testing.assert_array_equal(p.design, r["theta_final"])

    def test_an_exception_in_the_callback_stops_the_run_and_is_raised(self):
        p = surfsup.Problem.from_string(TEXT, "tiny", self.model)
        out = os.path.join(WORK, "raised")

        def progress(k, J, theta):
            raise KeyError("from the callback")

        with self.assertRaises(KeyError):
            p.optimize(out, progress=progress)
        self.assertTrue(os.path.exists(os.path.join(out, "history.h5")))

    def test_export_mesh_and_surface_toml(self):
        p = surfsup.Problem.from_string(TEXT, "tiny", self.model)
        path = os.path.join(WORK, "design.stl")
        p.export_mesh(path, 24)
        self.assertGreater(os.path.getsize(path), 1000)
        toml = p.surface_toml()
        self.assertIn("funnel", toml)
        self.assertIn("r1", toml)

    def test_the_gil_is_released_during_a_rollout(self):
        # 400 steps of the tiny model per rollout.
        p = surfsup.Problem.from_string(TEXT.replace("steps = 4", "steps = 400"), "long", self.model)
        ticks = [0]
        done = threading.Event()

        def count():
            while not done.is_set():
                ticks[0] += 1
                time.sleep(0.001)

        t = threading.Thread(target=count)
        t.start()
        # Repeat the rollout until 0.25 s have passed, however fast the machine: with the GIL held
        # the counter could only tick between rollouts (a handful of ticks), released it ticks
        # about once a millisecond throughout.
        start = time.perf_counter()
        rollouts = 0
        while time.perf_counter() - start < 0.25:
            p.evaluate()
            rollouts += 1
        seconds = time.perf_counter() - start
        done.set()
        t.join()
        self.assertGreater(ticks[0], 0.3 * seconds / 0.001, f"{rollouts} rollouts")


if __name__ == "__main__":
    unittest.main()
