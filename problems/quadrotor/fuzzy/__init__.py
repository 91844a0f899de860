"""The fuzzy model of the inertia matrix: partitions, the regression ``A(b)``, the gene codec,
the identified model and its JSON document.

The second stage of :mod:`problems.quadrotor`: it builds on :mod:`~problems.quadrotor.physics`
only, and knows no fitting.

- :mod:`.partitions`: Zadeh partitions, breakpoint derivatives, rule products, TSK regressors;
- :mod:`.bspline`: B-spline fuzzy partitions (order 2-4) and their x- and knot-derivatives;
- :mod:`.families`: :class:`MembershipFamily`, the pluggable membership family (Zadeh or
  B-spline);
- :mod:`.support`: the training samples in each knot interval (a transition the data do not
  support);
- :mod:`.tsk`: :class:`TSKSystem`, one identified TSK system of any family;
- :mod:`.entry_structure`: which of phi, theta each entry of D depends on;
- :mod:`.regression`: ``A(b)`` and its derivatives over samples, the entries and structures;
- :mod:`.genes`: 16-bit integer genes <-> breakpoints per partition;
- :mod:`.fuzzy_model`: :class:`FuzzyInertiaModel` (D(q), torques, JSON);
- :mod:`.model_document`: ``model.json`` validated field by field (:class:`ModelError`).
"""

from problems.quadrotor.fuzzy.entry_structure import (
    FULL_ENTRIES,
    entries_from_inputs,
    entries_spec,
    parse_entries,
)
from problems.quadrotor.fuzzy.families import FAMILY_SPECS, ZADEH, MembershipFamily, parse_family
from problems.quadrotor.fuzzy.fuzzy_model import STEEP_WIDTH, FuzzyInertiaModel, load_model
from problems.quadrotor.fuzzy.genes import (
    GENE_BITS,
    GENE_MAX,
    decode_genes,
    encode_groups,
    split_groups,
    uniform_genes,
)
from problems.quadrotor.fuzzy.model_document import ModelError
from problems.quadrotor.fuzzy.partitions import (
    breakpoints,
    check_memberships,
    partition,
    replace_factor,
    rule_product,
    uniform_breakpoints,
)
from problems.quadrotor.fuzzy.regression import (
    PAPER_ENTRIES,
    Entry,
    TorqueRegression,
    partition_names,
    stack_torques,
)

__all__ = [
    "FAMILY_SPECS",
    "FULL_ENTRIES",
    "ZADEH",
    "MembershipFamily",
    "entries_from_inputs",
    "entries_spec",
    "parse_entries",
    "parse_family",
    "GENE_BITS",
    "GENE_MAX",
    "PAPER_ENTRIES",
    "STEEP_WIDTH",
    "Entry",
    "FuzzyInertiaModel",
    "ModelError",
    "TorqueRegression",
    "breakpoints",
    "check_memberships",
    "decode_genes",
    "encode_groups",
    "load_model",
    "partition",
    "partition_names",
    "replace_factor",
    "rule_product",
    "stack_torques",
    "uniform_breakpoints",
    "split_groups",
    "uniform_genes",
]
