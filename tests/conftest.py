"""Puts ``tests/`` on ``sys.path`` (pytest's rootdir-less import mode adds a conftest's folder), so the oracles shared
by several test folders import by name: ``lazy_reference`` (the scalar reference of the lazily applied traces that
both engines translate)."""
