"""The FMUs' default build folder: build/fmus in a checkout, a per-user cache folder for an
installed package (the installed case itself: tests/cli/test_install.py)."""
from master import locations
from master.fmu import DEFAULT_BUILD_DIR, FMU_COMMON, FMU_SOURCES
from master.native import NATIVE_SOURCES
from tests.helpers import ROOT


def test_a_checkout_builds_into_its_build_folder():
    assert locations.in_checkout(ROOT)
    assert DEFAULT_BUILD_DIR == ROOT / "build" / "fmus"
    assert all(p.is_file() and p.is_relative_to(ROOT / "fmus") for p in [*FMU_SOURCES.values(), FMU_COMMON,
                                                                         *NATIVE_SOURCES])


def test_an_installed_package_builds_into_the_users_cache(tmp_path, monkeypatch):
    site = tmp_path / "site-packages"
    dist_info = site / "pantocat-1.2.3.dist-info"
    dist_info.mkdir(parents=True)
    (dist_info / "METADATA").write_text("Metadata-Version: 2.1\nName: pantocat\nVersion: 1.2.3\n")
    (site / "pyproject.toml").write_text('[project]\nname = "someone-else"\n')    # not a checkout of pantocat
    assert not locations.in_checkout(site)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    build = locations.installed_build_dir(site)
    assert build.parent == tmp_path / "cache" / "pantocat" / "fmus" / "1.2.3"
    assert build != locations.installed_build_dir(tmp_path / "other")      # one folder per installation
    monkeypatch.setenv("XDG_CACHE_HOME", "relative")                          # ignored, as XDG says
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert locations.installed_build_dir(site).is_relative_to(tmp_path / "home" / ".cache" / "pantocat" / "fmus")
