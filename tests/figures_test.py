#!/usr/bin/python3
"""plotting.save_all (notebooks-data/plotting.py): figures drawn on several processes are the
bytes of drawing them one by one; a figure is reused only while its inputs, the scripts and its
own files are unchanged; a damaged stamp is named and ignored; the figure cache gives a new
folder the same bytes and redraws a damaged entry.

    /usr/bin/python3 tests/figures_test.py     (ctest `figures`; exit 77 without matplotlib)
"""
import io
import os
import sys
import tempfile
import unittest
from contextlib import redirect_stderr, redirect_stdout

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "notebooks-data"))
try:
    import plotting
except ImportError as e:  # no python3-matplotlib
    print(f"SKIPPED: {e}")
    sys.exit(77)

NF = len(plotting.FORMATS)


def names(base):
    return sorted(f"{base}.{fmt}" for fmt in plotting.FORMATS)


def line_figure(path):
    """A figure drawn from the numbers in a text file."""
    with open(path) as f:
        values = [float(v) for v in f.read().split()]
    fig, axes = plotting.subplots(1, 1)
    axes[0, 0].plot(values, label=r"$k_P$")
    plotting.legend_outside(axes[0, 0])
    return fig


class SaveAllTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.folder = self.dir.name
        self.inputs = []
        for i in range(3):
            path = os.path.join(self.folder, f"in{i}.txt")
            with open(path, "w") as f:
                f.write(" ".join(str((k * (i + 2)) % 7) for k in range(20)))
            self.inputs.append(path)

    def tearDown(self):
        self.dir.cleanup()

    def jobs(self, folder=None):
        folder = folder or self.folder
        return [(os.path.join(folder, f"fig{i}"), lambda p=p: line_figure(p), [p])
                for i, p in enumerate(self.inputs)]

    def run_quietly(self, jobs, **kw):
        out, err = io.StringIO(), io.StringIO()
        with redirect_stdout(out), redirect_stderr(err):
            written = plotting.save_all(jobs, **kw)
        return written, out.getvalue(), err.getvalue()

    def read(self, name, folder=None):
        with open(os.path.join(folder or self.folder, name), "rb") as f:
            return f.read()

    def test_parallel_files_are_the_serial_ones(self):
        serial = os.path.join(self.folder, "serial")
        os.mkdir(serial)
        self.run_quietly(self.jobs(serial), processes=1)
        written, _, _ = self.run_quietly(self.jobs(), processes=2)
        self.assertEqual(len(written), 3 * NF)
        for i in range(3):
            for fmt in plotting.FORMATS:
                self.assertEqual(self.read(f"fig{i}.{fmt}"), self.read(f"fig{i}.{fmt}", serial))

    def test_unchanged_figures_are_reused_and_changed_ones_redrawn(self):
        self.assertEqual(len(self.run_quietly(self.jobs())[0]), 3 * NF)
        written, out, _ = self.run_quietly(self.jobs())
        self.assertEqual(written, [])
        self.assertIn("3 unchanged", out)
        # An input changes: only its figure is drawn again.
        with open(self.inputs[1], "a") as f:
            f.write(" 9")
        written, _, _ = self.run_quietly(self.jobs())
        self.assertEqual(sorted(os.path.basename(p) for p in written), names("fig1"))
        # A figure file removed or altered: drawn again.
        os.remove(os.path.join(self.folder, "fig0.png"))
        with open(os.path.join(self.folder, "fig2.pdf"), "ab") as f:
            f.write(b"edited")
        written, _, _ = self.run_quietly(self.jobs())
        self.assertEqual(sorted(os.path.basename(p) for p in written),
                         names("fig0") + names("fig2"))
        # TUNEBENCH_REDRAW=1 draws everything.
        os.environ["TUNEBENCH_REDRAW"] = "1"
        try:
            self.assertEqual(len(self.run_quietly(self.jobs())[0]), 3 * NF)
        finally:
            del os.environ["TUNEBENCH_REDRAW"]

    def test_a_damaged_stamp_is_named_and_ignored(self):
        self.run_quietly(self.jobs())
        stamp = os.path.join(self.folder, plotting.STAMP)
        for damage in ["{not json", '{"version": 99, "figures": {}}',
                       '{"version": 1, "figures": {"fig0": {"fingerprint": 3}}}', "\xff"]:
            with open(stamp, "w", encoding="latin-1") as f:
                f.write(damage)
            written, _, err = self.run_quietly(self.jobs())
            self.assertEqual(len(written), 3 * NF, damage)
            self.assertIn(stamp, err)
            self.assertIn("drawing every figure", err)
        # A folder where the stamp should be: named, ignored, figures still drawn.
        os.remove(stamp)
        os.mkdir(stamp)
        written, _, err = self.run_quietly(self.jobs()[:1], processes=1)
        self.assertEqual(len(written), NF)
        self.assertIn("not a regular file", err)
        self.assertIn("cannot record", err)

    def test_a_new_folder_copies_cached_figures_and_a_damaged_entry_is_redrawn(self):
        cache = os.path.join(self.folder, "cache")
        os.environ[plotting.CACHE_ENV] = cache
        try:
            first = os.path.join(self.folder, "first")
            os.mkdir(first)
            self.assertEqual(len(self.run_quietly(self.jobs(first))[0]), 3 * NF)
            entries = sorted(os.listdir(cache))
            self.assertEqual(len(entries), 3)
            # A new folder, the same inputs: every figure copied, byte for byte.
            second = os.path.join(self.folder, "second")
            os.mkdir(second)
            written, out, _ = self.run_quietly(self.jobs(second))
            self.assertEqual(written, [])
            self.assertIn("3 from the cache", out)
            for i in range(3):
                for fmt in plotting.FORMATS:
                    self.assertEqual(self.read(f"fig{i}.{fmt}", first),
                                     self.read(f"fig{i}.{fmt}", second))
            # ... and the copies are stamped: a rerun keeps them without the cache.
            del os.environ[plotting.CACHE_ENV]
            written, out, _ = self.run_quietly(self.jobs(second))
            self.assertEqual(written, [])
            os.environ[plotting.CACHE_ENV] = cache
            # A cached file altered: the entry is named, the figure drawn and the entry rewritten.
            damaged = os.path.join(cache, entries[0])
            png = [f for f in os.listdir(damaged) if f.endswith(".png")][0]
            with open(os.path.join(damaged, png), "ab") as f:
                f.write(b"edited")
            third = os.path.join(self.folder, "third")
            os.mkdir(third)
            written, _, err = self.run_quietly(self.jobs(third))
            self.assertEqual(len(written), NF)
            self.assertIn(damaged, err)
            self.assertIn("does not match its checksum", err)
            fourth = os.path.join(self.folder, "fourth")
            os.mkdir(fourth)
            self.assertEqual(self.run_quietly(self.jobs(fourth))[0], [])
            # A half-built entry a killed process left goes once it is an hour old.
            stale, fresh = os.path.join(cache, ".part-stale"), os.path.join(cache, ".part-fresh")
            for path in (stale, fresh):
                os.mkdir(path)
                with open(os.path.join(path, "fig0.png"), "wb") as f:
                    f.write(b"half")
            os.utime(stale, (0, 0))
            # At most CACHE_ENTRIES entries: the least recently used go.
            limit = plotting.CACHE_ENTRIES
            plotting.CACHE_ENTRIES = 2
            try:
                with open(self.inputs[0], "a") as f:
                    f.write(" 5")
                self.assertEqual(len(self.run_quietly(self.jobs(fourth))[0]), NF)
                self.assertEqual(sorted(e for e in os.listdir(cache) if not e.startswith(".")),
                                 sorted(e for e in os.listdir(cache) if len(e) == 64))
                self.assertEqual(len([e for e in os.listdir(cache) if len(e) == 64]), 2)
                self.assertFalse(os.path.exists(stale))
                self.assertTrue(os.path.exists(fresh))
            finally:
                plotting.CACHE_ENTRIES = limit
        finally:
            os.environ.pop(plotting.CACHE_ENV, None)

    def test_jobs_without_inputs_are_always_drawn(self):
        jobs = [(path, make) for path, make, _ in self.jobs()]
        self.assertEqual(len(self.run_quietly(jobs)[0]), 3 * NF)
        self.assertEqual(len(self.run_quietly(jobs)[0]), 3 * NF)


if __name__ == "__main__":
    unittest.main()
