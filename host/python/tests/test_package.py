"""The package itself: its exceptions, its type stubs against the module, an
import without numpy, and an install into a temporary prefix."""

import ast
import os
import pathlib
import subprocess
import sys

import pytest

import depthcue
from depthcue import _depthcue

STUBS = pathlib.Path(_depthcue.__file__).parent / "_depthcue.pyi"


def test_exceptions_are_the_builtin_kinds_too():
    assert issubclass(depthcue.InvalidArgument, ValueError)
    assert issubclass(depthcue.Timeout, TimeoutError)
    assert issubclass(depthcue.PermissionDenied, PermissionError)
    assert issubclass(depthcue.NotFound, LookupError)
    for cls in (depthcue.InvalidArgument, depthcue.Unavailable, depthcue.FailedPrecondition, depthcue.Aborted):
        assert issubclass(cls, depthcue.Error) and cls.code != depthcue.Error.code


def public(names):
    return {n for n in names if not n.startswith("_")}


def stub_tree():
    return ast.parse(STUBS.read_text())


def test_the_stubs_name_what_the_module_has():
    tree = stub_tree()
    stubbed = set()
    for node in tree.body:
        if isinstance(node, (ast.ClassDef, ast.FunctionDef)):
            stubbed.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            stubbed.add(node.target.id)
    assert public(stubbed) == public(dir(_depthcue)) - {"annotations"}


def test_the_stubs_name_each_classs_members():
    for node in stub_tree().body:
        if not isinstance(node, ast.ClassDef):
            continue
        members = set()
        for item in node.body:
            if isinstance(item, ast.FunctionDef):
                members.add(item.name)
            elif isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                members.add(item.target.id)
        cls = getattr(_depthcue, node.name)
        have = {n for n in public(dir(cls))}
        assert public(members) == have, node.name


def test_everything_public_has_a_docstring():
    for name in public(dir(_depthcue)):
        obj = getattr(_depthcue, name)
        if callable(obj):
            assert obj.__doc__, name


def test_import_without_numpy():
    # numpy is imported only when an array is made.
    code = ("import sys; sys.modules['numpy'] = None\n"
            "import depthcue\n"
            "assert 'focus.distance_m' in depthcue.config_paths()\n"
            "print('ok')\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=os.environ)
    assert r.returncode == 0 and r.stdout == "ok\n", r.stderr


@pytest.mark.skipif(not os.environ.get("DEPTHCUE_BUILD_DIR"), reason="needs DEPTHCUE_BUILD_DIR (CTest sets it)")
def test_install_into_a_prefix(tmp_path):
    cmake = os.environ.get("DEPTHCUE_CMAKE", "cmake")
    # The package and the host SDK's library it links (libdepthcue_host.so, component
    # host), as the Debian package python3-depthcue depends on libdepthcue-host.
    for component in ("host", "python"):
        r = subprocess.run([cmake, "--install", os.environ["DEPTHCUE_BUILD_DIR"], "--component", component,
                            "--prefix", str(tmp_path)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    site = tmp_path / os.environ.get("DEPTHCUE_PYTHON_INSTALL_DIR", "lib/python3/dist-packages")
    env = dict(os.environ, PYTHONPATH=str(site))
    r = subprocess.run([sys.executable, "-c", "import depthcue; print(depthcue.__file__); "
                        "print(len(depthcue.config_paths()))"], capture_output=True, text=True, env=env,
                       cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    where, n = r.stdout.split()
    assert where.startswith(str(site)) and int(n) > 10
    assert (site / "depthcue" / "_depthcue.pyi").exists() and (site / "depthcue" / "py.typed").exists()
