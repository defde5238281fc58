"""tools/setup.sh picks the kernel package virtme-ng boots by the distribution."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def kernel_pkg(os_release: Path) -> subprocess.CompletedProcess[str]:
    script = (f'set -euo pipefail; source <(sed -n "/^kernel_pkg()/,/^}}/p" {ROOT / "tools" / "setup.sh"}); '
              "kernel_pkg")
    return subprocess.run(["bash", "-c", script], capture_output=True, text=True,
                          env={"OS_RELEASE": str(os_release), "PATH": "/usr/bin:/bin"})


@pytest.mark.parametrize("text, package", [
    ('ID=ubuntu\nID_LIKE=debian\n', "linux-image-generic"),
    ('ID=linuxmint\nID_LIKE="ubuntu debian"\n', "linux-image-generic"),
    ('ID=debian\n', "linux-image-"),
    ('ID=raspbian\nID_LIKE=debian\n', "linux-image-"),
])
def test_kernel_package_by_distribution(tmp_path: Path, text: str, package: str) -> None:
    f = tmp_path / "os-release"
    f.write_text(text)
    r = kernel_pkg(f)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().startswith(package)
    if package == "linux-image-":
        arch = subprocess.run(["dpkg", "--print-architecture"], capture_output=True, text=True).stdout
        assert r.stdout.strip() == f"linux-image-{arch.strip()}"


def test_other_distribution_is_refused(tmp_path: Path) -> None:
    f = tmp_path / "os-release"
    f.write_text("ID=fedora\n")
    r = kernel_pkg(f)
    assert r.returncode != 0 and "ID=fedora" in r.stderr
