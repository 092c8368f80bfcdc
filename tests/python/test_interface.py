#!/usr/bin/python3
"""The Python interface against closed forms: free fall (velocity Verlet is exact for a constant force),
the Hertz normal force of a head-on contact, momentum and energy through an elastic impact, an observer
that stops a run, a saved state that continues to the same bytes, and bad input as ConfigError.
Run by ctest with PYTHONPATH at the build tree's python/ folder."""

import math
import os
import sys
import tempfile
import unittest

import numpy

import sigran

GLASS = """
[[materials]]
name = "glass"
youngs_modulus = 6.89e10
poisson_ratio = 0.21
density = 2450.0
"""


def scene(particles, interaction="damping_ratio = 0.0", gravity="[0.0, 0.0, 0.0]", extra=""):
    return ("[simulation]\nduration = 1e-3\ngravity = %s\nthreads = 1\n%s\n"
            "[domain]\nmin = [-0.05, -0.05, -0.05]\nmax = [0.05, 0.05, 0.05]\n" % (gravity, extra) + GLASS +
            '[[interactions]]\nmaterials = ["glass", "glass"]\nsliding_friction = 0.2\n%s\n' % interaction +
            particles)


def particle(name, x, v, radius=1e-3):
    return ('[[particles]]\nname = "%s"\nmaterial = "glass"\nradius = %r\nposition = [%r, 0.0, 0.0]\n'
            "velocity = [%r, 0.0, 0.0]\n" % (name, radius, x, v))


class FreeFall(unittest.TestCase):
    def test_verlet_is_exact_for_a_constant_force(self):
        sim = sigran.parse_scenario(scene(particle("a", 0.0, 0.3), gravity="[0.0, 0.0, -9.81]",
                                          extra="time_step = 1e-6")).simulation
        steps = 2000
        sim.run(steps)
        t = steps * 1e-6
        self.assertAlmostEqual(sim.time, t, delta=1e-18 * steps)
        x = sim.positions[0]
        v = sim.velocities[0]
        # Round-off only: each step adds a few ulps of the 6e-4 m displacement.
        self.assertAlmostEqual(x[0], 0.3 * t, delta=1e-12 * 0.3 * t * steps)
        self.assertAlmostEqual(x[2], -0.5 * 9.81 * t * t, delta=1e-12 * steps * 0.5 * 9.81 * t * t)
        self.assertAlmostEqual(v[2], -9.81 * t, delta=1e-13 * steps * 9.81 * t)
        self.assertEqual(sim.positions.shape, (1, 3))
        e = sim.energy()
        self.assertAlmostEqual(e["gravity_work_J"], e["kinetic_translational_J"] - 0.5 * sim.masses[0] * 0.09,
                               delta=1e-9 * e["gravity_work_J"])


class HeadOnImpact(unittest.TestCase):
    def setUp(self):
        self.sim = self.impact("")

    @staticmethod
    def impact(extra):
        text = scene(particle("left", -1.05e-3, 0.1) + particle("right", 1.05e-3, -0.1), extra=extra)
        return sigran.parse_scenario(text).simulation

    def test_normal_force_is_hertz(self):
        sim = self.sim
        sim.run_while(10**6, lambda t, k: sim.contact_count == 0)
        sim.run(10)  # into the contact
        c = sim.contacts()
        self.assertEqual(list(c["i"]), [0])
        self.assertEqual(list(c["j"]), [1])
        x = sim.positions
        overlap = 2e-3 - numpy.linalg.norm(x[0] - x[1])
        self.assertGreater(overlap, 0.0)
        e_star = 6.89e10 / (2.0 * (1.0 - 0.21**2))
        r_star = 0.5e-3
        elastic = 4.0 / 3.0 * e_star * math.sqrt(r_star) * overlap**1.5
        # No damping: the normal force is the elastic one, on i (the left bead) pointing left.
        self.assertAlmostEqual(c["normal_force_N"][0][0], -elastic, delta=1e-12 * elastic)
        self.assertEqual(c["normal"].shape, (1, 3))

    def test_elastic_rebound_conserves_momentum_and_energy(self):
        errors = []
        for fraction in (0.2, 0.1):  # of the Rayleigh step: about 40 and 80 steps per contact
            sim = self.impact("time_step_fraction = %r" % fraction)
            m = sim.masses
            kinetic0 = 0.5 * (m * numpy.sum(sim.velocities**2, axis=1)).sum()
            sim.run_while(10**6, lambda t, k: sim.contact_count == 0)
            sim.run_while(10**6, lambda t, k: sim.contact_count > 0)
            v = sim.velocities
            self.assertLess(abs((m[:, None] * v).sum(axis=0)).max(), 1e-15 * m[0] * 0.1)
            # Restitution 1 (no damping): the beads leave at the speed they came, but for the Verlet
            # error over the contact (measured 5e-5 of the speed at 0.2 of the Rayleigh step).
            self.assertAlmostEqual(v[0][0], -0.1, delta=2e-4 * 0.1)
            self.assertAlmostEqual(v[1][0], 0.1, delta=2e-4 * 0.1)
            errors.append(abs(sim.energy()["closure_error_J"]) / kinetic0)
        # Second order: half the step, about a quarter of the energy error (measured 1.1e-4, then 2.2e-5).
        self.assertLess(errors[0], 3e-4)
        self.assertLess(errors[1], errors[0] / 3.0)


class Running(unittest.TestCase):
    def test_observer_stops_the_run(self):
        sim = sigran.load_scenario(os.path.join(os.environ["SIGRAN_SOURCE_DIR"], "examples",
                                                "two_sphere_impact.toml")).simulation
        steps = sim.run_while(1000, lambda t, k: k < 123)
        self.assertEqual(steps, 123)
        self.assertEqual(sim.step_count, 123)

    def test_observer_that_raises_leaves_no_half_step(self):
        sim = sigran.parse_scenario(scene(particle("a", 0.0, 0.1))).simulation

        def observer(t, k):
            if k == 50:
                raise KeyError("stop here")
            return True

        with self.assertRaises(KeyError):
            sim.run_while(1000, observer)
        self.assertEqual(sim.step_count, 50)
        sim.energy()  # a pending half kick would make this raise
        self.assertAlmostEqual(sim.positions[0][0], 0.1 * sim.time, delta=1e-15)

    def test_saved_state_continues_to_the_same_bytes(self):
        sim = sigran.parse_scenario(scene(particle("left", -1.05e-3, 0.1) + particle("right", 1.05e-3, -0.1),
                                          interaction="restitution = 0.5")).simulation
        sim.run(2500)
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "state.ckpt")
            sim.save(path)
            sim.run(3000)
            again = sigran.Simulation.load(path)
            again.run(3000)
        self.assertTrue(numpy.array_equal(sim.positions, again.positions))
        self.assertTrue(numpy.array_equal(sim.velocities, again.velocities))
        self.assertEqual(sim.energy(), again.energy())

    def test_set_velocities(self):
        sim = sigran.parse_scenario(scene(particle("a", 0.0, 0.0))).simulation
        sim.set_velocities(numpy.array([[0.0, 0.2, 0.0]]))
        sim.run(10)
        self.assertAlmostEqual(sim.positions[0][1], 0.2 * sim.time, delta=1e-15)
        with self.assertRaises(ValueError):
            sim.set_velocities(numpy.zeros((2, 3)))


class BadInput(unittest.TestCase):
    def test_config_error_names_the_key(self):
        with self.assertRaises(sigran.ConfigError) as caught:
            sigran.parse_scenario(scene(particle("a", 0.0, 0.0, radius=-1e-3)), "bad.toml")
        self.assertIn("bad.toml", str(caught.exception))
        self.assertIn("radius", str(caught.exception))

    def test_failed_run_raises_its_one_line_reason(self):
        with tempfile.TemporaryDirectory() as d:
            with self.assertRaises(sigran.RunError) as caught:
                sigran.run_test(os.path.join(d, "missing.toml"), os.path.join(d, "out"))
        self.assertIn("missing.toml", str(caught.exception))


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
