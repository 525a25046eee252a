"""scripts/fetch_fonts.py --fontsource: the family selection, the lock, integrity, atomic and
idempotent unpacking, one error per failed package; the npm registry is a dict here (no network)."""

from __future__ import annotations

import base64
import hashlib
import io
import json
import sys
import tarfile
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))
import fetch_fonts as ff  # noqa: E402

from svgkit.datasets.fonts import extract_fonts  # noqa: E402
from test_fonts import build_font  # noqa: E402

R = ff.NPM_REGISTRY


def _tgz(files: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:
        for name, data in files.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    return buf.getvalue()


def _integrity(data: bytes) -> str:
    return "sha512-" + base64.b64encode(hashlib.sha512(data).digest()).decode()


FAMILIES = {
    "good-sans": {"family": "Good Sans", "id": "good-sans", "subsets": ["latin", "latin-ext", "greek"],
                  "weights": [400, 700], "styles": ["italic", "normal"], "defSubset": "latin", "category": "sans-serif"},
    "plain-serif": {"family": "Plain Serif", "id": "plain-serif", "subsets": ["latin"], "weights": [400],
                    "styles": ["normal"], "defSubset": "latin", "category": "serif"},
    "broken-mono": {"family": "Broken Mono", "id": "broken-mono", "subsets": ["latin"], "weights": [400],
                    "styles": ["normal"], "defSubset": "latin", "category": "monospace"},
    # not taken:
    "hindi-sans": {"family": "Hindi Sans", "id": "hindi-sans", "subsets": ["devanagari", "latin"], "weights": [400],
                   "styles": ["normal"], "defSubset": "latin", "category": "sans-serif"},
    "kana": {"family": "Kana", "id": "kana", "subsets": ["japanese", "latin"], "weights": [400],
             "styles": ["normal"], "defSubset": "japanese", "category": "serif"},
    "fancy": {"family": "Fancy", "id": "fancy", "subsets": ["latin"], "weights": [400], "styles": ["normal"],
              "defSubset": "latin", "category": "display"},
    "libre-barcode-39": {"family": "Libre Barcode 39", "id": "libre-barcode-39", "subsets": ["latin"],
                         "weights": [400], "styles": ["normal"], "defSubset": "latin", "category": "sans-serif"},
    "material-icons": {"family": "Material Icons", "id": "material-icons", "subsets": ["latin"], "weights": [400],
                       "styles": ["normal"], "defSubset": "latin", "category": "sans-serif"},
    "thin-only": {"family": "Thin Only", "id": "thin-only", "subsets": ["latin"], "weights": [100],
                  "styles": ["normal"], "defSubset": "latin", "category": "sans-serif"},
}


class Registry:
    """URL -> bytes, counting GETs; a package's manifest as ``/@fontsource%2F<id>/latest``."""

    def __init__(self, tmp: Path):
        self.urls: dict[str, bytes] = {}
        self.gets: list[str] = []
        meta = _tgz({ff.METADATA_FILE: json.dumps(FAMILIES).encode()})
        self.add("google-font-metadata", ff.METADATA_VERSION, meta)
        self.fonts = {}
        for fid, family in (("good-sans", "Good Sans"), ("plain-serif", "Plain Serif"), ("broken-mono", "Broken Mono")):
            files = {"package/LICENSE": b"OFL", "package/metadata.json": b"{}"}
            for w, s in ff.FONTSOURCE_STYLES:
                if w in FAMILIES[fid]["weights"] and s in FAMILIES[fid]["styles"]:
                    name = f"{fid}-latin-{w}-{s}.woff2"
                    font = build_font(tmp / name, family=family, style=f"{w}{s}", flavor="woff2").read_bytes()
                    files[f"package/files/{name}"] = font
                    files[f"package/files/{fid}-latin-{w}-{s}.woff"] = b"not taken"
            files[f"package/files/{fid}-cyrillic-400-normal.woff2"] = b"not taken"
            self.fonts[fid] = files
            self.add(f"@fontsource/{fid}", "5.0.0", _tgz(files))

    def add(self, package: str, version: str, tarball: bytes, integrity: str | None = None) -> None:
        name = package.replace("/", "%2F")
        url = f"{R}/{package}/-/{package.rsplit('/', 1)[-1]}-{version}.tgz"
        manifest = {"name": package, "version": version,
                    "dist": {"tarball": url, "integrity": integrity or _integrity(tarball)}}
        self.urls[f"{R}/{name}/{version}"] = self.urls[f"{R}/{name}/latest"] = json.dumps(manifest).encode()
        self.urls[url] = tarball

    def get(self, url: str, timeout: float = 60.0) -> bytes:
        self.gets.append(url)
        if url not in self.urls:
            raise ff.FetchError(f"{url}: HTTP Error 404: Not Found")
        return self.urls[url]


@pytest.fixture
def registry(tmp_path, monkeypatch):
    reg = Registry(tmp_path)
    monkeypatch.setattr(ff, "_http_get", reg.get)
    return reg


def _run(tmp_path, n=10, **kw):
    lines = []
    status = ff.run_fontsource(n, tmp_path / "fonts" / "fontsource", lock_path=tmp_path / "fontsource.lock",
                               jobs=2, log=lines.append, **kw)
    return status, lines


def test_selection_takes_latin_text_families_only():
    assert ff.select_families(FAMILIES, 10) == sorted(ff.select_families(FAMILIES, 10), key=ff.select_families(
        FAMILIES, 10).index)
    assert set(ff.select_families(FAMILIES, 10)) == {"good-sans", "plain-serif", "broken-mono"}
    assert set(ff.select_families(FAMILIES, 10, categories=("display",))) == {"fancy"}
    assert ff.select_families(FAMILIES, 10) == ff.select_families(FAMILIES, 10)  # deterministic
    assert ff.select_families(FAMILIES, 2) == ff.select_families(FAMILIES, 10)[:2]  # a larger n extends
    assert ff.wanted_files(FAMILIES["good-sans"]) == ["good-sans-latin-400-normal.woff2",
                                                      "good-sans-latin-700-normal.woff2",
                                                      "good-sans-latin-400-italic.woff2"]


def test_fetch_unpacks_the_wanted_woff2_pins_them_and_is_idempotent(tmp_path, registry):
    registry.add("@fontsource/broken-mono", "5.0.0", registry.urls[f"{R}/@fontsource/broken-mono/-/broken-mono-5.0.0.tgz"])
    status, lines = _run(tmp_path)
    assert status == 0, lines
    dest = tmp_path / "fonts" / "fontsource"
    assert sorted(p.name for p in (dest / "good-sans").iterdir()) == [
        ".version", "LICENSE", "good-sans-latin-400-italic.woff2", "good-sans-latin-400-normal.woff2",
        "good-sans-latin-700-normal.woff2", "metadata.json"]
    assert sorted(p.name for p in dest.iterdir()) == ["broken-mono", "good-sans", "plain-serif"]  # no staging left
    assert "3 families (3 fetched, 0 present, 0 failed), 5 WOFF2 files" in lines[-1]
    lock = ff.read_lock(tmp_path / "fontsource.lock")
    assert list(lock) == ff.select_families(FAMILIES, 10)
    assert lock["good-sans"]["version"] == "5.0.0" and lock["good-sans"]["integrity"].startswith("sha512-")
    # Again: nothing downloaded but the metadata; the lock is not rewritten.
    stamp = (tmp_path / "fontsource.lock").stat().st_mtime_ns
    registry.gets.clear()
    status, lines = _run(tmp_path)
    assert status == 0 and "(0 fetched, 3 present, 0 failed)" in lines[-1]
    assert not [u for u in registry.gets if "fontsource" in u]
    assert (tmp_path / "fontsource.lock").stat().st_mtime_ns == stamp
    # svgkit fonts reads what was fetched (WOFF2 through fontTools + brotli).
    report = extract_fonts([tmp_path / "fonts"], tmp_path / "glyphs")
    assert len(report.done) == 5 and report.families == 3 and not report.failed


def test_more_categories_append_to_the_lock_and_keep_its_order(tmp_path, registry):
    registry.add("@fontsource/fancy", "5.1.0",
                 _tgz({k.replace("plain-serif", "fancy"): v for k, v in registry.fonts["plain-serif"].items()}))
    assert _run(tmp_path, n=2)[0] == 0
    first = list(ff.read_lock(tmp_path / "fontsource.lock"))
    status, lines = _run(tmp_path, categories=("sans-serif", "serif", "monospace", "display"))
    lock = list(ff.read_lock(tmp_path / "fontsource.lock"))
    assert status == 0, lines
    assert lock[:2] == first and sorted(lock[2:]) == sorted({"broken-mono", "fancy", "good-sans", "plain-serif"}
                                                            - set(first))
    assert _run(tmp_path, n=1)[0] == 0 and list(ff.read_lock(tmp_path / "fontsource.lock")) == lock


def test_locked_version_is_fetched_not_the_latest(tmp_path, registry):
    _run(tmp_path)
    good = registry.fonts["good-sans"]
    registry.add("@fontsource/good-sans", "6.0.0", _tgz({k: v for k, v in good.items() if "italic" not in k}))
    registry.urls[f"{R}/@fontsource%2Fgood-sans/latest"] = registry.urls[f"{R}/@fontsource%2Fgood-sans/6.0.0"]
    status, lines = _run(tmp_path, force=True)
    assert status == 0, lines
    assert f"{R}/@fontsource/good-sans/-/good-sans-5.0.0.tgz" in registry.gets
    assert not [u for u in registry.gets if "6.0.0" in u]
    assert ff.read_lock(tmp_path / "fontsource.lock")["good-sans"]["version"] == "5.0.0"


def test_a_failed_package_is_one_error_and_the_others_are_fetched(tmp_path, registry):
    tarball = registry.urls[f"{R}/@fontsource/broken-mono/-/broken-mono-5.0.0.tgz"]
    registry.add("@fontsource/broken-mono", "5.0.0", tarball, integrity=_integrity(tarball + b"x"))
    status, lines = _run(tmp_path)
    assert status == 1
    errors = [l for l in lines if l.startswith("error:")]
    assert len(errors) == 1 and "@fontsource/broken-mono" in errors[0] and "is not the pinned" in errors[0]
    dest = tmp_path / "fonts" / "fontsource"
    assert sorted(p.name for p in dest.iterdir()) == ["good-sans", "plain-serif"]  # nothing half-written
    assert "2 families (2 fetched, 0 present, 1 failed)" in lines[-1]
    assert "broken-mono" not in ff.read_lock(tmp_path / "fontsource.lock")
    # A package the registry does not have: the same, one line.
    del registry.urls[f"{R}/@fontsource%2Fbroken-mono/latest"]
    status, lines = _run(tmp_path)
    assert status == 1 and any("404" in l and "broken-mono" in l for l in lines)


def test_a_tarball_without_the_regular_woff2_fails_that_package(tmp_path, registry):
    files = {k: v for k, v in registry.fonts["plain-serif"].items() if not k.endswith("400-normal.woff2")}
    registry.add("@fontsource/plain-serif", "5.0.0", _tgz(files))
    status, lines = _run(tmp_path)
    assert status == 1 and any("lacks plain-serif-latin-400-normal.woff2" in l for l in lines)
    assert not (tmp_path / "fonts" / "fontsource" / "plain-serif").exists()


def test_cli_fontsource_only(tmp_path, registry, capsys, monkeypatch):
    monkeypatch.setattr(ff, "FONTSOURCE_LOCK", tmp_path / "fontsource.lock")  # not the committed one
    assert ff.main(["--dest", str(tmp_path / "fonts"), "--fontsource", "2", "--no-debian"]) == 0
    assert "2 families (2 fetched" in capsys.readouterr().out
    assert len(ff.read_lock(tmp_path / "fontsource.lock")) == 2
