"""virhc host tools (filled in by the host issue)."""
