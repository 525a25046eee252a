"""Command-line front ends: ``svgkit`` and ``svgnet`` (click). No logic lives here."""
