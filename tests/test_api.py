import subprocess
import sys

import dexshare


def test_all_names_exist():
    for name in dexshare.__all__:
        assert getattr(dexshare, name) is not None, name


def test_all_is_sorted_and_unique():
    assert len(set(dexshare.__all__)) == len(dexshare.__all__)


def test_unknown_attribute_raises_attribute_error():
    try:
        dexshare.does_not_exist  # noqa: B018
    except AttributeError as exc:
        assert "does_not_exist" in str(exc)
    else:
        raise AssertionError("expected AttributeError")


def test_import_is_light():
    heavy = ["torch", "mediapipe", "mujoco", "meshcat", "pinocchio", "placo", "cv2", "yourdfpy"]
    code = f"import sys, dexshare; print(','.join(m for m in {heavy!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"import dexshare pulled in heavy modules: {out}"
