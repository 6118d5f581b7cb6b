"""The simulated quadrotor: parameters, frames, rotors, sensors, PyBullet world, simulator
process. The only package that knows PyBullet."""
