import pytest


@pytest.fixture(autouse=True)
def _isolated_user_presets(tmp_path, monkeypatch):
    """Tests never read or write the real user's preset folders."""
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "xdg"))
    monkeypatch.delenv("SAUCEPAN_PRESETS", raising=False)


@pytest.fixture(scope="session")
def library():
    from saucepan import load_library

    return load_library()
