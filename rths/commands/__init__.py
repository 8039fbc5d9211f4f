"""Optional rths commands (plots, report), each with a register(app) hook for the main CLI."""
