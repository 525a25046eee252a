"""The ``svgnet`` command: SVG-Net on scene SVGs (torch is imported only inside commands)."""

from __future__ import annotations

import click


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
def main() -> None:
    """SVG-Net: trajectory prediction from scene SVGs."""


@main.command()
def info() -> None:
    """Print the versions and the device SVG-Net would run on."""
    import svgkit
    import svgnet
    from svgnet.device import pick_device

    import torch

    click.echo(f"svgnet {svgnet.__version__}, svgkit {svgkit.__version__}, torch {torch.__version__}")
    click.echo(f"device: {pick_device()}")


if __name__ == "__main__":  # pragma: no cover
    main()
