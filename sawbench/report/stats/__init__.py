"""Statistics: pure functions of numbers (no records, no DataFrames of trials, no plotting).

Intervals (Wilson, Welch, Fieller, Hodges-Lehmann), two-group tests (Fisher, Welch,
Mann-Whitney), the multiple-testing adjustment (Holm), logistic fits (IRLS, Firth) and
the smallest effects a design can detect. Each method has one name that the report and
``summary.json`` quote.

May import: numpy, scipy, statsmodels; nothing of sawbench.
"""
