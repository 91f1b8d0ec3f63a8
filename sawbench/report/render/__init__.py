"""Rendering: figures, HTML and the terminal, and the machinery that draws them fast.

The paper-style figures (``figures``, ``push_grids``, ``tradeoff``, ``search_figures``, ``walk_power``),
the report's figures as drawing jobs and their HTML entries (``figure_plan``),
HTML tables and the report template (``html``), the verdict in the terminal
(``terminal``), links to simulated traces (``trace_links``), the reward audit section
(``reward_audit``), and the drawing machinery: forked drawing processes
(``figure_jobs``, ``background``) and the text cache (``text_cache``).

May import: ``sawbench.report.verdict``, ``metrics`` and ``stats``; never the report's
top modules (``build``, ``summary``).
"""
