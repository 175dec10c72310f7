"""The Python module (python/dexfem) over the build's libdexfem.so: views
over the engine's buffers (read-only, stale after a step), errors with the
engine's messages, runs to an RLD and to the end (the hash of `dexfem run`),
the series rows, checkpoints, a stop from another thread and Ctrl-C.
meson test runs it with DEXFEM_LIB, PYTHONPATH and DX_BUILD_DIR set; short
runs only (a 60-particle box to 1 % RLD, about a second each)."""
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import unittest

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'python'))
import dexfem  # noqa: E402

SMALL = 'scenes/direct-shear-small.json'
QUICK = {'generator.count': 60, 'shear_box.length': 3, 'shear_box.height': 1.5,
         'shear_box.target_void_ratio': 0, 'shear_box.rld_end': 0.01, 'breakage.enabled': False}


def quick():
    return dexfem.Simulation(SMALL, set=QUICK)


_alone = {}


def quick_to_end():
    """Hash and rows of the quick scene run to its end alone (computed once)."""
    if not _alone:
        with quick() as sim:
            sim.run()
            _alone.update(hash=sim.hash, rows=len(sim.rows), steps=sim.state.step)
    return _alone


class Views(unittest.TestCase):
    def test_views_are_read_only_engine_arrays(self):
        with quick() as sim:
            sim.step(400)
            p, c = sim.particles, sim.contacts
            self.assertEqual(len(p), sim.state.particles)
            self.assertEqual(len(c), sim.state.contacts)
            self.assertEqual(p.x.shape, (len(p),))
            self.assertEqual(p.x.dtype, np.float64)
            self.assertEqual(p.id.dtype, np.int32)
            self.assertEqual(p.lx.shape, (p.vertex_count,))
            self.assertEqual(int(p.vert_count.sum()), p.vertex_count)
            # the same buffer, not a copy: two views of one generation share memory
            self.assertTrue(np.shares_memory(p.x, sim.particles.x))
            self.assertFalse(p.x.flags.writeable)
            with self.assertRaises(ValueError):
                p.x[0] = 1.0
            walls = (p.flags & dexfem.WALL) != 0
            self.assertTrue(walls.any() and not walls.all())
            self.assertTrue((c.i < c.j).all() and (c.fn >= 0).all())
            self.assertEqual(len(sim.cracks), 0)
            self.assertEqual(sim.fragments.fragments, 0)

    def test_stale_view_raises(self):
        with quick() as sim:
            sim.step(10)
            p = sim.particles
            g = sim.generation
            self.assertEqual(p.generation, g)
            self.assertFalse(p.stale)
            p.x
            sim.step(1)
            self.assertEqual(sim.generation, g + 1)
            self.assertTrue(p.stale)
            with self.assertRaises(dexfem.StaleView):
                p.x
            with self.assertRaises(dexfem.StaleView):
                len(p)
            self.assertTrue(isinstance(dexfem.StaleView('a', 'b'), dexfem.Error))
            self.assertEqual(len(sim.particles.x), sim.state.particles)


class Errors(unittest.TestCase):
    def test_errors_carry_the_engine_message(self):
        with self.assertRaises(dexfem.Error) as e:
            dexfem.Simulation(SMALL, set={'materials[0].kn': -5})
        self.assertEqual(e.exception.status, 'scene error')
        self.assertIn('kn', e.exception.message)
        with self.assertRaises(dexfem.Error) as e:
            dexfem.Simulation('scenes/no-such-scene.json')
        self.assertIn('no-such-scene.json', str(e.exception))
        with self.assertRaises(dexfem.Error) as e:
            dexfem.Simulation('scenes/examples/falling-box.json').run(until_rld=0.1)
        self.assertIn('shear box', e.exception.message)
        with quick() as sim:
            with self.assertRaises(dexfem.Error) as e:
                sim.restore('/tmp/dexfem-no-such-checkpoint.dxc')
            self.assertIn('dexfem-no-such-checkpoint.dxc', e.exception.message)
        sim.close()
        with self.assertRaises(dexfem.Error):
            sim.step(1)


class Runs(unittest.TestCase):
    def test_run_to_the_end_is_dexfem_runs(self):
        alone = quick_to_end()
        bd = os.environ.get('DX_BUILD_DIR')
        if not bd:
            self.skipTest('DX_BUILD_DIR not set')
        with tempfile.TemporaryDirectory() as d:
            cmd = [os.path.join(bd, 'dexfem'), 'run', SMALL, '--out', d, '--quiet', '--no-figures']
            for k, v in QUICK.items():
                cmd += ['--set', '%s=%s' % (k, json.dumps(v))]
            subprocess.run(cmd, check=True)
            with open(os.path.join(d, 'run.json')) as f:
                counters = json.load(f)['counters']
        self.assertEqual('%016x' % alone['hash'], counters['state_hash'])
        self.assertEqual(alone['rows'], counters['series_rows'])
        self.assertEqual(alone['steps'], counters['steps'])

    def test_run_until_rld_then_on_and_series(self):
        with quick() as sim:
            sim.run(until_rld=0.005)
            s = sim.state
            self.assertEqual(s.phase, 'shearing')
            self.assertTrue(0.005 <= s.rld < 0.0051 and not s.finished)
            sim.run()
            self.assertTrue(sim.state.finished)
            self.assertEqual(sim.hash, quick_to_end()['hash'])
            series = sim.series
            self.assertEqual(set(series), set(sim.columns))
            self.assertEqual(len(series['step']), len(sim.rows))
            self.assertEqual(len(sim.rows), quick_to_end()['rows'])
            self.assertTrue((np.diff(series['step']) > 0).all())
            shear = series['phase'] == dexfem.PHASES.index('shearing')
            self.assertTrue((np.diff(series['rld'][shear]) > 0).all())
            # the last row is the current state's
            self.assertEqual(sim.row()['step'], series['step'][-1])

    def test_checkpoint_round_trip(self):
        with tempfile.TemporaryDirectory() as d, quick() as a, quick() as b:
            path = os.path.join(d, 'state.dxc')
            a.step(2500)
            a.checkpoint(path)
            h1 = a.hash
            a.step(1500)
            b.restore(path)
            self.assertEqual(b.hash, h1)
            g = a.generation
            a.restore(path)
            self.assertEqual(a.generation, g + 1)
            self.assertEqual(a.hash, h1)
            a.step(1500)
            b.step(1500)
            self.assertEqual(a.hash, b.hash)

    def test_stop_from_another_thread(self):
        with quick() as sim:
            timer = threading.Timer(0.3, sim.stop)
            timer.start()
            with self.assertRaises(dexfem.Interrupted) as e:
                sim.run()
            timer.join()
            self.assertEqual(e.exception.status, 'interrupted')
            self.assertFalse(sim.state.finished)
            sim.run()
            self.assertEqual(sim.hash, quick_to_end()['hash'])

    def test_ctrl_c_stops_the_run_and_restores_the_handler(self):
        before = signal.getsignal(signal.SIGINT)
        ticks = []

        def tick():  # runs while the engine holds no GIL
            while len(ticks) < 1000 and not done.is_set():
                ticks.append(1)
                done.wait(0.001)

        done = threading.Event()
        with quick() as sim:
            t = threading.Thread(target=tick)
            t.start()
            timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
            timer.start()
            with self.assertRaises(KeyboardInterrupt):
                sim.run()
            done.set()
            t.join()
            timer.join()
            self.assertIs(signal.getsignal(signal.SIGINT), before)
            step = sim.state.step
            self.assertTrue(0 < step < quick_to_end()['steps'])
            self.assertGreater(len(ticks), 10)
            # consistent after the stop: it runs on to the same end
            sim.run()
            self.assertEqual(sim.hash, quick_to_end()['hash'])


if __name__ == '__main__':
    unittest.main(verbosity=2)
