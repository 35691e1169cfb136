"""The page's three.js is the npm registry's, unmodified, and ships in the package.

``server/static/vendor/three.json`` names the npm package, its version, the tarball's
integrity (the registry's sha512) and each vendored file's sha256. The first test checks
the files against it offline; the second fetches the tarball with ``npm pack`` (npm is
installed by .ci/run) and compares the bytes. Without npm or the registry it skips,
unless ARMJOG_REQUIRE_BROWSER is set (as in CI): then it fails.
"""

from __future__ import annotations

import base64
import glob
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tarfile
from pathlib import Path

import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:  # the package's own fallback (pyproject: tomli before 3.11)
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "armjog"
VENDOR = PACKAGE / "server" / "static" / "vendor"
MANIFEST = json.loads((VENDOR / "three.json").read_text())


def vendored_files() -> list[Path]:
    return sorted(p for p in (VENDOR / "three").rglob("*") if p.is_file())


def test_the_vendored_files_are_the_manifests_and_nothing_else() -> None:
    files = {str(p.relative_to(VENDOR / "three")): p for p in vendored_files()}
    assert sorted(files) == sorted(MANIFEST["sha256"])
    for name, path in files.items():
        assert hashlib.sha256(path.read_bytes()).hexdigest() == MANIFEST["sha256"][name], name
    licence = (VENDOR / "three" / "LICENSE").read_text()
    assert licence.startswith("The MIT License") and "three.js authors" in licence


def test_the_package_data_ships_the_vendored_files() -> None:
    """What setuptools includes: the package-data globs, expanded as it does (recursive)."""
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())
    patterns = data["tool"]["setuptools"]["package-data"]["armjog"]
    shipped = {
        (PACKAGE / f).resolve()
        for pattern in patterns
        for f in glob.glob(pattern, root_dir=PACKAGE, recursive=True)
        if (PACKAGE / f).is_file()
    }
    for path in vendored_files():
        assert path.resolve() in shipped, path
    assert (PACKAGE / "server" / "static" / "view3d.js").resolve() in shipped


def test_the_vendored_files_are_the_npm_tarballs_bytes(tmp_path: Path) -> None:
    npm = shutil.which("npm")
    spec = f"{MANIFEST['name']}@{MANIFEST['version']}"
    try:
        if npm is None:
            raise OSError("npm is not installed")
        subprocess.run(
            [npm, "pack", "--silent", spec],
            cwd=tmp_path,
            check=True,
            capture_output=True,
            timeout=300,
        )
    except (OSError, subprocess.SubprocessError) as exc:
        if os.environ.get("ARMJOG_REQUIRE_BROWSER"):
            pytest.fail(f"ARMJOG_REQUIRE_BROWSER is set but npm pack {spec} failed: {exc}")
        pytest.skip(f"npm pack {spec} is not possible here: {exc}")
    tarball = tmp_path / MANIFEST["tarball"]
    digest = base64.b64encode(hashlib.sha512(tarball.read_bytes()).digest()).decode()
    assert f"sha512-{digest}" == MANIFEST["integrity"]
    with tarfile.open(tarball) as archive:
        for path in vendored_files():
            name = "package/" + str(path.relative_to(VENDOR / "three"))
            member = archive.extractfile(name)
            assert member is not None, name
            assert member.read() == path.read_bytes(), name
