"""A small FMU for testing the orchestrator: signals of every type, and failures on demand."""
