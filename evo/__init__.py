"""evo: a generic island-model multi-objective genetic algorithm.

The package knows nothing about quadrotors: a user brings a :class:`evo.problem.Problem`
(a genome layout plus a vectorised ``evaluate``) and a configuration, and the engine evolves
islands of Gray-coded binary genomes on a chosen evaluation backend.
"""

__version__ = "0.1.0"
