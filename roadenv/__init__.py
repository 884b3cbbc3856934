"""roadenv: a reinforcement-learning benchmark for semi-active vehicle ride control.

Layers, each a subpackage:

- :mod:`roadenv.road` - ISO 8608 spectra, four-wheel coherent random roads with the
  seed paper's frequency compensation, estimators, IRI, road files.
- :mod:`roadenv.vehicle` - the seed paper's 7-DOF full-vehicle ride model as one
  batched core.
- :mod:`roadenv.comfort` - ISO 2631-1 frequency weightings and ride metrics.
- :mod:`roadenv.envs` - the ``RoadRide-v0`` Gymnasium environment and its vector forms.
- :mod:`roadenv.cli` - the ``roadenv`` command line.
"""

__version__ = "0.1.0"
