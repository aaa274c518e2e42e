"""Readers and writers of odometry logs (I/O layer: the math core never imports it)."""
