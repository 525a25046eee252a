#!/usr/bin/env python3
"""Fetch real fonts from Debian packages for ``svgkit fonts``: DejaVu, Liberation, Noto.

The packages (``PACKAGES``) are downloaded with ``apt-get download`` (no root needed, only the
apt package lists; run ``apt-get update`` once if they are missing) into a temporary folder and
unpacked with ``dpkg-deb -x`` into ``.cache/fonts/<package>/`` at the repository root by default
(``.cache/`` is git-ignored)::

    python scripts/fetch_fonts.py                 # fetch what is missing, print what is there
    python scripts/fetch_fonts.py --dest /tmp/f   # another folder
    python scripts/fetch_fonts.py --force         # fetch again even if present
    python scripts/fetch_fonts.py --extra         # also EXTRA_PACKAGES: 14 more Latin font packages
    svgkit fonts .cache/fonts -o .cache/glyphs    # then extract the glyphs

Idempotent: a package whose folder holds a ``.version`` stamp is left alone. Each package is
unpacked into a temporary sibling folder that is renamed into place only once ``dpkg-deb`` has
succeeded, so an interrupted run never leaves a half-unpacked package that a later run would
take for a good one. The versions are whatever the machine's apt lists offer (Debian stable's
fonts change rarely); the stamp records which one was unpacked.

Exit status: 0 on success, 2 when apt-get or dpkg-deb is missing, 1 when a download or unpack fails.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent

#: Where the fonts go unless told otherwise.
DEFAULT_DEST = REPO_ROOT / ".cache" / "fonts"

#: The Debian packages: DejaVu (Sans, Serif, Mono and their styles), Liberation (metric clones
#: of Arial, Times New Roman, Courier New) and Noto's core set (Latin and many other scripts).
PACKAGES = ("fonts-dejavu-core", "fonts-dejavu-extra", "fonts-liberation", "fonts-noto-core")

#: ``--extra``: more Latin families from Debian, for a glyph classifier that is tested on
#: families it never saw (the three packages above hold 15 usable families only): the URW
#: PostScript 35, TeX Gyre, GNU FreeFont, Carlito/Caladea, Lato, Open Sans, Roboto,
#: Cantarell, Inter, Fira Code, Linux Libertine, Latin Modern, GFS Didot.
EXTRA_PACKAGES = ("fonts-urw-base35", "fonts-texgyre", "fonts-freefont-ttf", "fonts-crosextra-carlito",
                  "fonts-crosextra-caladea", "fonts-lato", "fonts-open-sans", "fonts-roboto-unhinted",
                  "fonts-cantarell", "fonts-inter", "fonts-firacode", "fonts-linuxlibertine", "fonts-lmodern",
                  "fonts-gfs-didot")

FONT_SUFFIXES = (".ttf", ".otf", ".ttc", ".otc", ".woff", ".woff2")


class FetchError(Exception):
    """A download or unpack failed; the message says which package and why."""


def _run(cmd: list[str], cwd: Path | None = None) -> str:
    out = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if out.returncode != 0:
        raise FetchError(f"{' '.join(cmd)} failed ({out.returncode}): {out.stderr.strip() or out.stdout.strip()}")
    return out.stdout


def installed_version(dest: Path, package: str) -> str | None:
    """The version unpacked under ``dest/package``, or None if it is not there."""
    stamp = dest / package / ".version"
    return stamp.read_text().strip() if stamp.is_file() else None


def font_files(folder: Path) -> list[Path]:
    """The font files under a folder (what ``svgkit fonts`` will read), sorted."""
    return sorted(p for p in folder.rglob("*") if p.suffix.lower() in FONT_SUFFIXES and p.is_file())


def fetch(package: str, dest: Path) -> str:
    """Download and unpack one package into ``dest/package``; returns its version."""
    with tempfile.TemporaryDirectory(prefix="fetch-fonts-") as tmp:
        tmp_path = Path(tmp)
        _run(["apt-get", "download", package], cwd=tmp_path)
        debs = sorted(tmp_path.glob(f"{package}_*.deb"))
        if not debs:
            raise FetchError(f"{package}: apt-get download gave no .deb file")
        version = _run(["dpkg-deb", "-f", str(debs[0]), "Version"]).strip()
        dest.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{package}.", dir=dest))
        try:
            _run(["dpkg-deb", "-x", str(debs[0]), str(staging)])
            (staging / ".version").write_text(version + "\n")
            target = dest / package
            if target.exists():
                shutil.rmtree(target)
            staging.rename(target)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
    return version


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dest", type=Path, default=DEFAULT_DEST, help=f"target folder (default: {DEFAULT_DEST})")
    parser.add_argument("--force", action="store_true", help="download and unpack even if present")
    parser.add_argument("--extra", action="store_true", help="also the EXTRA_PACKAGES (more Latin families)")
    args = parser.parse_args(argv)

    for tool in ("apt-get", "dpkg-deb"):
        if shutil.which(tool) is None:
            print(f"error: {tool} not found (a Debian or Ubuntu machine is needed)", file=sys.stderr)
            return 2
    status = 0
    for package in PACKAGES + (EXTRA_PACKAGES if args.extra else ()):
        version = None if args.force else installed_version(args.dest, package)
        action = "present"
        if version is None:
            try:
                version = fetch(package, args.dest)
            except FetchError as e:
                print(f"error: {e}", file=sys.stderr)
                if "Unable to locate package" in str(e):
                    print("  (no apt package lists? run `apt-get update` once)", file=sys.stderr)
                status = 1
                continue
            action = "fetched"
        n = len(font_files(args.dest / package))
        print(f"{package} {version}: {n} font files ({action})")
    total = len(font_files(args.dest)) if args.dest.is_dir() else 0
    print(f"{total} font files under {args.dest}")
    return status


if __name__ == "__main__":
    sys.exit(main())
