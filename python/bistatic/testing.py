# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The module's QA runner (tests that need the real LTE captures show as skipped in ctest), and
the command-line tests' runner and simulated-scene fixture (:func:`cli`, :class:`SimulatedScene`).

A QA file marks such tests with :func:`needs_shared_data` and ends with :func:`main`. CMake
registers the file twice (``python/bistatic/CMakeLists.txt``, ``tests/CMakeLists.txt``): NAME
runs the other tests, NAME_shared_data (argument ``--shared-data``) only the marked ones. A run
in which every selected test was skipped exits with :data:`SKIP_RETURN_CODE`, which ctest
reports as "Skipped" (SKIP_RETURN_CODE property); the reasons are in the test's output.
"""

import os
import shutil
import subprocess
import sys
import tempfile
import unittest

SKIP_RETURN_CODE = 77
SHARED_DATA_ARG = "--shared-data"


def shared_data_dir():
    """$BISTATIC_SHARED_DIR/data (ctest sets the variable from the CMake cache)."""
    return os.path.join(os.environ.get("BISTATIC_SHARED_DIR", "/work/shared"), "data")


def needs_shared_data(*paths):
    """Decorator of a test (method or class) that reads these files (absolute, or relative to
    shared_data_dir()): skipped with the missing path as reason when one is absent."""
    full = [os.path.join(shared_data_dir(), p) for p in paths]
    missing = [p for p in full if not os.path.exists(p)]
    reason = (f"real LTE capture {missing[0]} not found (set BISTATIC_SHARED_DIR or "
              f"-DBISTATIC_SHARED_DIR)") if missing else ""

    def mark(test):
        test.needs_shared_data = True
        return unittest.skipIf(bool(missing), reason)(test)
    return mark


def cli_command(*args):
    """`gr-bistatic ARGS` as this Python runs it (the module on its path, not the installed one)."""
    return [sys.executable, "-m", "gnuradio.bistatic.cli", *args]


def cli(*args, cwd=None, check=True, timeout=900):
    """Runs `gr-bistatic ARGS` in `cwd` as a user does (a subprocess); returns the
    CompletedProcess (text stdout, stderr). check: a non-zero exit raises AssertionError
    holding the command and its stderr."""
    p = subprocess.run(cli_command(*args), cwd=cwd, capture_output=True, text=True,
                       timeout=timeout)
    if check and p.returncode != 0:
        raise AssertionError(f"gr-bistatic {' '.join(args)} failed ({p.returncode}):\n{p.stderr}")
    return p


class SimulatedScene(unittest.TestCase):
    """Tests on scenes simulated once per class, in a temporary folder outside the checkout.

    setUpClass makes ``cls.tmp`` (prefix ``PREFIX``) and, for each ``name: [args]`` of
    ``SCENES``, runs ``gr-bistatic simulate ARGS --out NAME`` there (relative, as a user
    does); ``cls.scenario``/``cls.truth`` are the first scene's scenario.yml and truth.csv.
    tearDownClass removes the folder.
    """
    PREFIX = "bistatic_test_"
    SCENES = {}

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix=cls.PREFIX)
        try:
            for name, args in cls.SCENES.items():
                cli("simulate", *args, "--out", name, cwd=cls.tmp)
        except BaseException:
            shutil.rmtree(cls.tmp, ignore_errors=True)
            raise
        if cls.SCENES:
            first = os.path.join(cls.tmp, next(iter(cls.SCENES)))
            cls.sim = first
            cls.scenario = os.path.join(first, "scenario.yml")
            cls.truth = os.path.join(first, "truth.csv")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)


def _flat(suite):
    for t in suite:
        if isinstance(t, unittest.TestSuite):
            yield from _flat(t)
        else:
            yield t


def _marked(test):
    method = getattr(test, getattr(test, "_testMethodName", ""), None)
    return bool(getattr(method, "needs_shared_data", False) or
                getattr(type(test), "needs_shared_data", False))


def _skip_reason(test):
    """The reason a test is marked skipped with, or None."""
    for obj in (getattr(test, getattr(test, "_testMethodName", ""), None), type(test)):
        if getattr(obj, "__unittest_skip__", False):
            return getattr(obj, "__unittest_skip_why__", "skipped")
    return None


def main(argv=None):
    """Run the tests of __main__: with --shared-data only those marked needs_shared_data, else
    the others (or the tests named in argv, as unittest takes them). Exit 1 on a failure,
    SKIP_RETURN_CODE when every selected test was skipped."""
    argv = sys.argv[1:] if argv is None else list(argv)
    want = SHARED_DATA_ARG in argv
    names = [a for a in argv if not a.startswith("-")]  # e.g. qa_x.test_y: those tests only
    module = sys.modules["__main__"]
    loader = unittest.defaultTestLoader
    suite = loader.loadTestsFromNames(names, module) if names else \
        loader.loadTestsFromModule(module)
    tests = [t for t in _flat(suite) if names or _marked(t) == want]
    reasons = [_skip_reason(t) for t in tests]
    if tests and all(reasons):  # the class set-ups (simulations) would be wasted
        for t, why in zip(tests, reasons):
            print(f"{t.id()} ... skipped {why!r}")
        sys.exit(SKIP_RETURN_CODE)
    result = unittest.TextTestRunner(verbosity=2).run(unittest.TestSuite(tests))
    if not result.wasSuccessful():
        sys.exit(1)
    if tests and len(result.skipped) == result.testsRun:
        sys.exit(SKIP_RETURN_CODE)
    sys.exit(0)
