"""The verdict: controller against controller, and simulation against hardware.

The comparisons table (``compare``), the push comparison model (``pushmodel``, its J50
ratio's profile interval in ``ratioprofile``), the
verdict rows with their claims under Holm's family-wise control (``rows``), the
sentences they read as (``statements``) and the text shared by the HTML and the terminal
(``format``, ``reasons``).

May import: ``sawbench.report.metrics`` and ``sawbench.report.stats``; never ``render``
or the report's top modules.
"""
