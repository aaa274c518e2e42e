"""Studies on the papers and the bundled real robot (tables, reproduction, the demo report)."""
