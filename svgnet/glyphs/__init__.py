"""Glyph classification: data (labels, class sets, split by family), classify (train, eval), report."""
