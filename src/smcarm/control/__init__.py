"""Controllers, references and their building blocks."""
