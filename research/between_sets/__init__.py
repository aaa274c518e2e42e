"""Research studies: scripts run from the repository root; results in docs/research."""
