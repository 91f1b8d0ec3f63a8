"""The vocabulary of sawbench, defined once: a planned trial, its record, and the record's fields.

Everything else (campaign planning, the store, every entry path, the report, the forms,
the simulation) reads these definitions; nothing below this package imports from above it.
"""
