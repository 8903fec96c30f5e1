"""Scenario files (TOML): schema, validation and the shipped presets."""

from smcarm.scenario.schema import SETTINGS, Scenario, ScenarioError, load, preset_names, to_toml

__all__ = ["SETTINGS", "Scenario", "ScenarioError", "load", "preset_names", "to_toml"]
