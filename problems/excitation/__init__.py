"""Excitation design: the paper's second open problem as a second problem on the ``evo`` engine.

Modules, one job each:

* :mod:`~problems.excitation.design`: limits and the sum-of-sines parameters <-> genes codec;
* :mod:`~problems.excitation.flyability`: squared rotor speeds along a trajectory;
* :mod:`~problems.excitation.information`: D-criterion, condition number and rank at
  reference partitions;
* :mod:`~problems.excitation.assessment`: one trajectory judged (criteria, limits, rotors);
* :mod:`~problems.excitation.problem`: :class:`ExcitationProblem`, the engine's view;
* :mod:`~problems.excitation.choice`: the design chosen from a GA run's front;
* :mod:`~problems.excitation.scaling`: the largest flyable version of a trajectory shape;
* :mod:`~problems.excitation.document`: the designed parameters as a validated JSON file.
"""
