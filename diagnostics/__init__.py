"""GearWatch diagnostics: recordings in, condition features and wear matches out.

May import simulator/; never app/ (see docs/architecture.md).
"""
