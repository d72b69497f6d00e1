"""The scenario file: its TOML schema, field types, registries of choices and the library.

:mod:`.config` (the pydantic models and :func:`~scenarios.schema.config.load_scenario`),
:mod:`.schema_types` (bounded field types), :mod:`.robot_kinds` (``[robot] kind``) and
:mod:`.library` (the scenarios shipped in ``scenarios/library/*.toml``).
"""
