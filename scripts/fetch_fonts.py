#!/usr/bin/env python3
"""Fetch real fonts for ``svgkit fonts``: Debian packages (DejaVu, Liberation, Noto...) and Google Fonts from npm.

The packages (``PACKAGES``) are downloaded with ``apt-get download`` (no root needed, only the
apt package lists; run ``apt-get update`` once if they are missing) into a temporary folder and
unpacked with ``dpkg-deb -x`` into ``.cache/fonts/<package>/`` at the repository root by default
(``.cache/`` is git-ignored)::

    python scripts/fetch_fonts.py                 # fetch what is missing, print what is there
    python scripts/fetch_fonts.py --dest /tmp/f   # another folder
    python scripts/fetch_fonts.py --force         # fetch again even if present
    python scripts/fetch_fonts.py --extra         # also EXTRA_PACKAGES: 14 more Latin font packages
    python scripts/fetch_fonts.py --fontsource 500  # also 500 Google Fonts families from npm (@fontsource/*)
    python scripts/fetch_fonts.py --no-debian --fontsource 1000 --categories sans-serif,serif,monospace,display
    svgkit fonts .cache/fonts -o .cache/glyphs    # then extract the glyphs

Idempotent: a package whose folder holds a ``.version`` stamp is left alone. Each package is
unpacked into a temporary sibling folder that is renamed into place only once ``dpkg-deb`` has
succeeded, so an interrupted run never leaves a half-unpacked package that a later run would
take for a good one. The versions are whatever the machine's apt lists offer (Debian stable's
fonts change rarely); the stamp records which one was unpacked.

``--fontsource [N]`` (default N = 500) also fetches N Google Fonts families as packaged on npm
by Fontsource (``@fontsource/<id>``, OFL or Apache licensed), straight from the npm registry
(no npm needed), into ``DEST/fontsource/<id>/``: the ``latin`` subset's WOFF2 files for 400
normal, 700 normal and 400 italic where the family has them (``FONTSOURCE_STYLES``), the
package's LICENSE and metadata.json. The families: those of the pinned
``google-font-metadata`` package (``METADATA_VERSION``) whose default subset is Latin and whose
other subsets are only Latin's companions (``LATIN_COMPANIONS``: latin-ext, vietnamese, greek,
cyrillic...; a family with devanagari or arabic is another script's font first), with a
regular style, in the text categories (sans-serif, serif, monospace; ``--categories`` adds
``display``, ``handwriting``), without the barcode, icon, symbol and placeholder fonts
(``NOT_LETTERS``); sorted by id, shuffled with seed 0, the first N. ``scripts/fontsource.lock``
(committed) pins each package's version and tarball sha512: a locked family is fetched at
that version and checked against it, a new one at the registry's latest, then added. A family
is skipped when its folder's ``.version`` stamp matches the lock; each is unpacked into a
staging folder renamed into place; a failed package is one ``error:`` line and the others go on.

Exit status: 0 on success, 2 when apt-get or dpkg-deb is missing, 1 when a download or unpack fails.
"""

from __future__ import annotations

import argparse
import base64
import hashlib
import io
import json
import os
import random
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path
from contextlib import contextmanager
from typing import Iterable, Iterator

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


@contextmanager
def staged(dest: Path, name: str, stamp: str) -> Iterator[Path]:
    """A staging folder in ``dest`` for the block to fill; then stamped with ``stamp`` (what
    :func:`installed_version` reads) and renamed to ``dest/name`` in place of what was there.
    A failing or interrupted block leaves nothing: the staging folder is removed, an
    earlier ``dest/name`` stays."""
    dest.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{name}.", dir=dest))
    try:
        staging.chmod(0o755)  # mkdtemp's 0700 would stay on the renamed folder
        yield staging
        (staging / ".version").write_text(stamp + "\n")
        target = dest / name
        if target.exists():
            shutil.rmtree(target)
        staging.rename(target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def fetch(package: str, dest: Path) -> str:
    """Download and unpack one package into ``dest/package``; returns its version."""
    with tempfile.TemporaryDirectory(prefix="fetch-fonts-") as tmp:
        tmp_path = Path(tmp)
        _run(["apt-get", "download", package], cwd=tmp_path)
        debs = sorted(tmp_path.glob(f"{package}_*.deb"))
        if not debs:
            raise FetchError(f"{package}: apt-get download gave no .deb file")
        version = _run(["dpkg-deb", "-f", str(debs[0]), "Version"]).strip()
        with staged(dest, package, version) as staging:
            _run(["dpkg-deb", "-x", str(debs[0]), str(staging)])
    return version


# --- Google Fonts from npm: @fontsource/* -------------------------------------------------------

#: The registry (the only network the fontsource path uses).
NPM_REGISTRY = "https://registry.npmjs.org"
#: The Google Fonts metadata (family, category, subsets, weights, styles of every family), as
#: packaged on npm by the Fontsource project; pinned so the family list is the same everywhere.
METADATA_PACKAGE, METADATA_VERSION = "google-font-metadata", "6.0.8"
METADATA_FILE = "package/data/google-fonts-v1.json"
#: The committed list of what ``--fontsource`` fetched: every package with its exact version and
#: the registry's sha512 of its tarball (a re-run fetches the same bytes or fails on a mismatch).
FONTSOURCE_LOCK = Path(__file__).resolve().parent / "fontsource.lock"
#: ``--fontsource`` without a number.
DEFAULT_FONTSOURCE = 500
#: Google Fonts categories taken by default: text faces. ``display`` and ``handwriting`` (812
#: families) hold the decorative and script fonts; ``--categories`` adds them.
TEXT_CATEGORIES = ("sans-serif", "serif", "monospace")
#: Families whose "letters" are not letters although Google lists a Latin subset: barcodes,
#: icon and symbol sets, placeholder ("redacted", "flow") and chart fonts.
NOT_LETTERS = re.compile(r"barcode|icons?\b|symbols|emoji|^flow-|redacted|^linefont|^wavefont|^blokk")
#: The files taken from each package (``files/<id>-latin-<weight>-<style>.woff2``), when the
#: family has them: regular, bold, italic.
FONTSOURCE_STYLES = ((400, "normal"), (700, "normal"), (400, "italic"))
#: The subsets a Latin family may have besides ``latin``: a family with any other (devanagari,
#: arabic, japanese...) is a font of another script first (Noto Sans Ethiopic, Anek Bangla).
LATIN_COMPANIONS = frozenset({"latin", "latin-ext", "vietnamese", "cyrillic", "cyrillic-ext", "greek", "greek-ext",
                              "math", "symbols"})
_MAX_TARBALL = 64 << 20


def _http_get(url: str, timeout: float = 60.0) -> bytes:
    """GET a registry URL (the one network call; tests replace it)."""
    import urllib.request

    req = urllib.request.Request(url, headers={"Accept": "application/json, application/octet-stream",
                                               "User-Agent": "svgnet-fetch-fonts"})
    with urllib.request.urlopen(req, timeout=timeout) as r:
        data = r.read(_MAX_TARBALL + 1)
    if len(data) > _MAX_TARBALL:
        raise FetchError(f"{url}: larger than {_MAX_TARBALL >> 20} MB")
    return data


def _get(url: str) -> bytes:
    try:
        return _http_get(url)
    except FetchError:
        raise
    except Exception as e:  # URLError, HTTPError, timeouts: one line naming the URL
        raise FetchError(f"{url}: {e}") from e


def _check_integrity(data: bytes, integrity: str, what: str) -> None:
    algo, _, want = integrity.partition("-")
    if algo not in ("sha512", "sha384", "sha256", "sha1"):
        raise FetchError(f"{what}: unknown integrity {integrity!r}")
    got = base64.b64encode(hashlib.new(algo, data).digest()).decode()
    if got != want:
        raise FetchError(f"{what}: tarball {algo} {got[:16]}... is not the pinned {want[:16]}...")


def _manifest(package: str, version: str) -> dict:
    """The registry's manifest of ``package@version`` (``version`` may be ``latest``)."""
    name = package.replace("/", "%2F") if package.startswith("@") else package
    try:
        return json.loads(_get(f"{NPM_REGISTRY}/{name}/{version}"))
    except json.JSONDecodeError as e:
        raise FetchError(f"{package}@{version}: the registry's answer is not JSON ({e})") from e


def _tarball(manifest: dict, what: str) -> bytes:
    dist = manifest.get("dist") or {}
    if "tarball" not in dist or "integrity" not in dist:
        raise FetchError(f"{what}: the registry's manifest has no dist.tarball/integrity")
    if not dist["tarball"].startswith(NPM_REGISTRY + "/"):
        raise FetchError(f"{what}: tarball outside the registry: {dist['tarball']}")
    data = _get(dist["tarball"])
    _check_integrity(data, dist["integrity"], what)
    return data


def google_families(metadata: bytes | None = None) -> dict[str, dict]:
    """``{id: {family, category, subsets, weights, styles, defSubset, ...}}`` from the pinned
    ``google-font-metadata`` tarball (downloaded when ``metadata`` is None)."""
    if metadata is None:
        metadata = _tarball(_manifest(METADATA_PACKAGE, METADATA_VERSION), f"{METADATA_PACKAGE}@{METADATA_VERSION}")
    with tarfile.open(fileobj=io.BytesIO(metadata), mode="r:gz") as tar:
        member = tar.extractfile(METADATA_FILE)
        if member is None:
            raise FetchError(f"{METADATA_PACKAGE}@{METADATA_VERSION}: no {METADATA_FILE}")
        return json.load(member)


def eligible(meta: dict, categories: Iterable[str] = TEXT_CATEGORIES) -> bool:
    """A Latin text family: Latin is its default subset and its other subsets are only
    :data:`LATIN_COMPANIONS`, it has a regular (400 normal) style, its category is one of
    ``categories`` and its id is not one of :data:`NOT_LETTERS`."""
    subsets = set(meta.get("subsets", ()))
    return (meta.get("defSubset") == "latin" and "latin" in subsets and subsets <= LATIN_COMPANIONS
            and meta.get("category") in tuple(categories) and 400 in meta.get("weights", ())
            and "normal" in meta.get("styles", ()) and not NOT_LETTERS.search(meta.get("id", "")))


def select_families(families: dict[str, dict], n: int, categories: Iterable[str] = TEXT_CATEGORIES,
                    seed: int = 0) -> list[str]:
    """``n`` eligible ids: the eligible ids sorted, shuffled with ``random.Random(seed)``, the
    first ``n`` (so a larger ``n`` extends a smaller one's list)."""
    ids = sorted(i for i, m in families.items() if eligible({"id": i, **m}, categories))
    random.Random(seed).shuffle(ids)
    return ids[:n]


def wanted_files(meta: dict) -> list[str]:
    """The WOFF2 file names to take from a family's package (:data:`FONTSOURCE_STYLES`)."""
    return [f"{meta['id']}-latin-{w}-{s}.woff2" for w, s in FONTSOURCE_STYLES
            if w in meta.get("weights", ()) and s in meta.get("styles", ())]


def read_lock(path: Path = FONTSOURCE_LOCK) -> dict[str, dict]:
    """``{id: {id, family, category, version, integrity, files}}`` from the lock file (empty if none)."""
    if not path.is_file():
        return {}
    out = {}
    for line in path.read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            entry = json.loads(line)
            out[entry["id"]] = entry
    return out


def write_lock(entries: Iterable[dict], path: Path = FONTSOURCE_LOCK) -> None:
    """One JSON object per line, in selection order, written atomically."""
    lines = [f"# @fontsource/* packages fetched by scripts/fetch_fonts.py --fontsource, chosen from "
             f"{METADATA_PACKAGE}@{METADATA_VERSION}",
             "# (eligible(): Latin default subset, 400 normal, the categories asked for (text by default); "
             "seeded shuffle). One package per line: id, version, tarball integrity, files taken."]
    lines += [json.dumps(e, sort_keys=True) for e in entries]
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    os.replace(tmp, path)


def fetch_fontsource(entry: dict, dest: Path) -> int:
    """Download ``@fontsource/<id>@<version>``, check its integrity, unpack the wanted WOFF2
    files and the license into ``dest/<id>/`` (a staging folder renamed into place); returns
    the tarball's size in bytes."""
    what = f"@fontsource/{entry['id']}@{entry['version']}"
    data = _tarball({"dist": {"tarball": entry["tarball"], "integrity": entry["integrity"]}}, what)
    with staged(dest, entry["id"], f"{entry['version']} {entry['integrity']}") as staging:
        wanted = {f"package/files/{f}": f for f in entry["files"]}
        wanted.update({"package/LICENSE": "LICENSE", "package/metadata.json": "metadata.json"})
        found = set()
        with tarfile.open(fileobj=io.BytesIO(data), mode="r:gz") as tar:
            for member in tar:
                if member.name in wanted and member.isfile():
                    (staging / wanted[member.name]).write_bytes(tar.extractfile(member).read())
                    found.add(member.name)
        missing = [wanted[m] for m in wanted if m not in found and m.endswith(".woff2")]
        if missing:
            raise FetchError(f"{what}: the tarball lacks {', '.join(missing)}")
    return len(data)


def resolve(family_id: str, meta: dict, locked: dict | None) -> dict:
    """The lock entry of one family: the locked one, or the registry's latest version now."""
    if locked is not None:
        return locked
    m = _manifest(f"@fontsource/{family_id}", "latest")
    dist = m.get("dist") or {}
    if "tarball" not in dist or "integrity" not in dist:
        raise FetchError(f"@fontsource/{family_id}: the registry's manifest has no dist.tarball/integrity")
    return {"id": family_id, "family": meta.get("family", family_id), "category": meta.get("category"),
            "version": m["version"], "tarball": dist["tarball"], "integrity": dist["integrity"],
            "files": wanted_files({"id": family_id, **meta})}


def run_fontsource(n: int, dest: Path, categories: Iterable[str] = TEXT_CATEGORIES, force: bool = False,
                   lock_path: Path = FONTSOURCE_LOCK, jobs: int = 8, log=print) -> int:
    """Fetch ``n`` families into ``dest`` (see the module doc); returns the exit status."""
    import concurrent.futures as cf

    t0 = time.monotonic()
    lock = read_lock(lock_path)
    try:
        families = google_families()
    except FetchError as e:
        log(f"error: {e}")
        return 1
    ids = select_families(families, n, categories)
    if len(ids) < n:
        log(f"note: {len(ids)} eligible families (asked for {n})")
    status, entries, fetched, present, failed, nbytes = 0, {}, 0, 0, 0, 0

    def one(fid: str) -> tuple[str, dict | None, str, int]:
        try:
            entry = resolve(fid, families[fid], lock.get(fid))
            if not force and installed_version(dest, fid) == f"{entry['version']} {entry['integrity']}":
                return fid, entry, "present", 0
            return fid, entry, "fetched", fetch_fontsource(entry, dest)
        except (FetchError, OSError, tarfile.TarError, KeyError) as e:
            return fid, None, f"error: @fontsource/{fid}: {e}", 0

    with cf.ThreadPoolExecutor(max(1, jobs)) as pool:
        for fid, entry, action, size in pool.map(one, ids):
            if entry is None:
                log(action)
                failed += 1
                status = 1
                continue
            entries[fid] = entry
            fetched += action == "fetched"
            present += action == "present"
            nbytes += size
    # The lock keeps every family it knew, in its order (a smaller n or other categories neither
    # forget nor reorder them); families new to it follow in selection order.
    order = list(lock) + [i for i in ids if i not in lock]
    merged = [entries.get(i) or lock[i] for i in order if i in entries or i in lock]
    if merged != [lock[i] for i in lock]:
        write_lock(merged, lock_path)
    fonts = sum(len(list((dest / i).glob("*.woff2"))) for i in entries)
    others = sorted(p.name for p in dest.iterdir() if p.is_dir() and not p.name.startswith(".")
                    and p.name not in set(ids)) if dest.is_dir() else []
    if others:
        log(f"note: {len(others)} folders under {dest} are not in this selection (left as they are; "
            f"svgkit fonts reads them too): {', '.join(others[:5])}{'...' if len(others) > 5 else ''}")
    log(f"fontsource: {len(entries)} families ({fetched} fetched, {present} present, {failed} failed), "
        f"{fonts} WOFF2 files under {dest}, {nbytes / 1e6:.1f} MB downloaded in {time.monotonic() - t0:.0f} s")
    return status


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dest", type=Path, default=DEFAULT_DEST, help=f"target folder (default: {DEFAULT_DEST})")
    parser.add_argument("--force", action="store_true", help="download and unpack even if present")
    parser.add_argument("--extra", action="store_true", help="also the EXTRA_PACKAGES (more Latin families)")
    parser.add_argument("--fontsource", type=int, nargs="?", const=DEFAULT_FONTSOURCE, default=None, metavar="N",
                        help=f"also N Google Fonts families from npm's @fontsource/* (default N: {DEFAULT_FONTSOURCE})")
    parser.add_argument("--categories", default=",".join(TEXT_CATEGORIES),
                        help="--fontsource: Google Fonts categories, comma-separated (also: display, handwriting)")
    parser.add_argument("--no-debian", action="store_true", help="only the --fontsource families")
    args = parser.parse_args(argv)

    status = 0
    if args.fontsource is not None:
        if args.fontsource < 1:
            parser.error("--fontsource N: N must be at least 1")
        categories = tuple(c.strip() for c in args.categories.split(",") if c.strip())
        status = run_fontsource(args.fontsource, args.dest / "fontsource", categories, force=args.force,
                                lock_path=FONTSOURCE_LOCK,
                                log=lambda m: print(m, file=sys.stderr if m.startswith("error") else sys.stdout))
        if args.no_debian:
            return status
    for tool in ("apt-get", "dpkg-deb"):
        if shutil.which(tool) is None:
            print(f"error: {tool} not found (a Debian or Ubuntu machine is needed)", file=sys.stderr)
            return 2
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
