#!/usr/bin/env python3
"""Install the real-world SVG icon corpora that svgkit's benchmarks and corpus tests use.

The corpora are five open-source icon sets published as npm packages. They are
installed with ``npm`` (the only thing needed besides Python's standard library)
into a cache folder, ``.cache/corpora/`` at the repository root by default::

    python scripts/fetch_corpora.py                  # install (if needed) and print counts
    python scripts/fetch_corpora.py --dest /tmp/c    # another cache folder
    python scripts/fetch_corpora.py --force          # reinstall even if up to date

Every package is pinned to an exact version (``PINNED``), so every machine gets
byte-identical files. The script is idempotent: when the pinned versions are
already installed under ``DEST/npm`` it does nothing but print the counts. An
install goes into a temporary sibling folder that replaces ``DEST/npm`` only
once npm has succeeded, so an interrupted run never leaves a half-installed
corpus that a later run would mistake for a good one.

Other scripts import it for the file lists::

    from fetch_corpora import icon_sets, install
    sets = icon_sets(install(dest))   # {"mdi": [Path, ...], ...}; installs only if needed

(``benchmarks/_corpus.py`` does that import for the benchmarks.)

Exit status: 0 on success, 2 when npm is missing, 1 when npm fails or the
installed packages do not hold the expected icon folders.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "DEFAULT_DEST",
    "ICON_SETS",
    "PINNED",
    "CorpusError",
    "IconSet",
    "NpmMissingError",
    "icon_sets",
    "install",
    "installed_versions",
    "is_installed",
    "npm_root",
]

REPO_ROOT = Path(__file__).resolve().parent.parent

#: Where the corpora live unless told otherwise (the repository ignores ``.cache/``).
DEFAULT_DEST = REPO_ROOT / ".cache" / "corpora"

#: Exact versions, looked up once with ``npm view NAME version`` and pinned so the
#: corpus never changes under the benchmarks. Bump deliberately, all at once.
PINNED: dict[str, str] = {
    "@mdi/svg": "7.4.47",
    "bootstrap-icons": "1.13.2",
    "@tabler/icons": "3.56.0",
    "feather-icons": "4.29.2",
    "lucide-static": "1.87.0",
}


@dataclass(frozen=True)
class IconSet:
    """Where one icon set's SVG files sit inside its npm package.

    ``folders`` are relative to the package folder; only ``*.svg`` files directly
    inside them are icons. Other SVGs the packages ship (sprites, font glyph
    sheets, tabler's ``categories/`` copies of the outline icons) are left out on
    purpose: they are either duplicates or not icons.
    """

    name: str
    package: str
    folders: tuple[str, ...]


#: The five sets, by the short name used in reports and ``icon_sets()`` keys.
ICON_SETS: tuple[IconSet, ...] = (
    IconSet("mdi", "@mdi/svg", ("svg",)),
    IconSet("bootstrap", "bootstrap-icons", ("icons",)),
    # @tabler/icons ships its icons as icons/outline/*.svg and icons/filled/*.svg;
    # categories/outline/<Category>/*.svg repeats the outline icons, so skip it.
    IconSet("tabler", "@tabler/icons", ("icons/outline", "icons/filled")),
    IconSet("feather", "feather-icons", ("dist/icons",)),
    IconSet("lucide", "lucide-static", ("icons",)),
)


class CorpusError(RuntimeError):
    """The corpora could not be installed or are not where they should be."""


class NpmMissingError(CorpusError):
    """No ``npm`` executable was found."""


def npm_root(dest: Path) -> Path:
    """The ``node_modules`` folder that holds the packages for cache folder ``dest``."""
    return Path(dest) / "npm" / "node_modules"


def installed_versions(dest: Path) -> dict[str, str | None]:
    """The version of each pinned package installed under ``dest`` (``None`` when absent)."""
    return _versions_in(npm_root(dest))


def _versions_in(node_modules: Path) -> dict[str, str | None]:
    versions: dict[str, str | None] = {}
    for package in PINNED:
        manifest = node_modules / package / "package.json"
        try:
            versions[package] = str(json.loads(manifest.read_text("utf-8"))["version"])
        except (OSError, ValueError, KeyError, TypeError):
            versions[package] = None
    return versions


def is_installed(dest: Path) -> bool:
    """Whether every package is installed under ``dest`` at exactly its pinned version."""
    return installed_versions(dest) == PINNED


def _find_npm() -> str:
    npm = shutil.which("npm")
    if npm is None:
        raise NpmMissingError(
            "npm was not found on PATH; install Node.js and npm (for example "
            "`apt-get install npm`) and run this script again"
        )
    return npm


def install(dest: Path = DEFAULT_DEST, *, force: bool = False, quiet: bool = False) -> Path:
    """Install the pinned packages under ``dest`` unless they already are; return ``dest``.

    Raises :class:`NpmMissingError` when npm is missing and :class:`CorpusError`
    when npm fails.
    """
    dest = Path(dest)
    if not force and is_installed(dest):
        return dest
    npm = _find_npm()
    dest.mkdir(parents=True, exist_ok=True)
    final = dest / "npm"
    # Install beside the final folder (same file system, so the swap is a rename)
    # and only swap it in once npm has succeeded.
    staging = Path(tempfile.mkdtemp(prefix="npm.partial-", dir=dest))
    cmd = [
        npm,
        "install",
        "--prefix",
        str(staging),
        "--no-save",  # no package.json / lock file to keep: the pins live here
        "--ignore-scripts",  # icon data only; never run package install scripts
        "--no-audit",
        "--no-fund",
        "--no-update-notifier",
        "--loglevel=error",
        *(f"{name}@{version}" for name, version in PINNED.items()),
    ]
    if not quiet:
        print("installing " + " ".join(cmd[-len(PINNED) :]) + f" into {final}", file=sys.stderr)
    try:
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        except OSError as exc:
            raise CorpusError(f"could not run npm ({npm}): {exc}") from exc
        if proc.returncode != 0:
            output = (proc.stderr or proc.stdout).strip()
            raise CorpusError(f"npm install failed (exit {proc.returncode}):\n{output}")
        got = _versions_in(staging / "node_modules")
        if got != PINNED:
            raise CorpusError(f"npm installed unexpected versions: {got}, wanted {PINNED}")
        if final.exists():
            shutil.rmtree(final)
        os.replace(staging, final)
    finally:
        if staging.exists():
            shutil.rmtree(staging, ignore_errors=True)
    return dest


def icon_sets(dest: Path = DEFAULT_DEST) -> dict[str, list[Path]]:
    """Map each icon set's short name to the sorted list of its icon SVG files.

    Raises :class:`CorpusError` when a set's folder is missing or holds no SVG
    (run :func:`install` / this script first).
    """
    root = npm_root(Path(dest))
    sets: dict[str, list[Path]] = {}
    for icon_set in ICON_SETS:
        files: list[Path] = []
        for folder in icon_set.folders:
            where = root / icon_set.package / folder
            if not where.is_dir():
                raise CorpusError(
                    f"{icon_set.name}: {where} is missing; run scripts/fetch_corpora.py"
                    + (f" --dest {dest}" if Path(dest) != DEFAULT_DEST else "")
                )
            files.extend(p for p in where.glob("*.svg") if p.is_file())
        if not files:
            raise CorpusError(f"{icon_set.name}: no SVG files under {root / icon_set.package}")
        sets[icon_set.name] = sorted(files)
    return sets


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="Install the pinned SVG icon sets from npm and print how many icons each holds."
    )
    parser.add_argument(
        "--dest",
        type=Path,
        default=DEFAULT_DEST,
        help=f"cache folder (default: {DEFAULT_DEST.relative_to(REPO_ROOT)}/ in the repository)",
    )
    parser.add_argument(
        "--force", action="store_true", help="reinstall even if the pinned versions are present"
    )
    args = parser.parse_args(argv)

    dest: Path = args.dest.resolve()
    try:
        was_installed = is_installed(dest) and not args.force
        install(dest, force=args.force)
        sets = icon_sets(dest)
    except NpmMissingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except CorpusError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1

    print(f"corpora in {dest} ({'already installed' if was_installed else 'installed'})")
    by_name = {s.name: s for s in ICON_SETS}
    total_files = total_bytes = 0
    for name, files in sets.items():
        size = sum(p.stat().st_size for p in files)
        total_files += len(files)
        total_bytes += size
        package = by_name[name].package
        print(
            f"  {name:<10} {len(files):>6} icons  {size / 1e6:6.2f} MB  {package}@{PINNED[package]}"
        )
    print(f"  {'total':<10} {total_files:>6} icons  {total_bytes / 1e6:6.2f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
