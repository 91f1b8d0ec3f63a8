"""Adaptive search for the push boundary in simulation (QUEST+; see docs/search.md).

A protocol's ``search:`` section replaces the fixed grid of a push test, per direction x
duration, by a sequence of pushes each placed where it tells most about the force at
which survival crosses 50 %.
"""
from .design import METHOD, SearchDesign, search_force_range, search_forces
from .estimate import CREDIBLE, SearchEstimate, TargetEstimate, weighted_quantiles
from .psychometric import quantile_offset, success_probability

__all__ = [
    "CREDIBLE", "METHOD", "SearchDesign", "SearchEstimate", "TargetEstimate", "quantile_offset",
    "search_force_range", "search_forces", "success_probability", "weighted_quantiles",
]
