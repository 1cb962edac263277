"""python/saucepan/_core.pyi types the compiled module: every public name of saucepan._core is in the stub and every
name of the stub is in the module; classes have the same bases, properties (and which are settable), static methods
and constructors; and every function's parameter names, their order and their defaults are pybind11's."""

import ast
import inspect
import re
import tomllib

import pytest

from saucepan import _core

from tests.helpers import ROOT

STUB = ROOT / "python" / "saucepan" / "_core.pyi"
PYBIND_INTERNAL = {"_pybind11_conduit_v1_"}


# --- pybind11's side: the signature line of each docstring ---------------------------------------------------------

def split_top(text, sep=","):
    """Split at top-level separators (not inside brackets or quotes)."""
    parts, depth, quote, cur = [], 0, None, ""
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        elif ch == sep and depth == 0:
            parts.append(cur)
            cur = ""
            continue
        cur += ch
    if cur.strip():
        parts.append(cur)
    return parts


def runtime_signatures(obj, name):
    """[(param names, {name: default text or None})] of a pybind11 function, one entry per overload."""
    doc = obj.__doc__ or ""
    lines = doc.splitlines()
    if len(lines) > 1 and lines[1].strip() == "Overloaded function.":
        heads = [re.sub(r"^\d+\.\s*", "", ln) for ln in lines if re.match(rf"^\d+\.\s*{name}\(", ln)]
    else:
        heads = [lines[0]] if lines else []
    out = []
    for head in heads:
        m = re.match(rf"^{re.escape(name)}\((.*)\)\s*->", head)
        assert m, f"{name}: no pybind11 signature in its docstring: {head!r}"
        names, defaults = [], {}
        for part in split_top(m.group(1)):
            arg, _, default = part.partition("=")
            pname = arg.split(":")[0].strip()
            if pname == "self":
                continue
            names.append(pname)
            defaults[pname] = default.strip() or None
        out.append((names, defaults))
    return out


def literal(text):
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


# --- the stub's side -----------------------------------------------------------------------------------------------

def stub_tree():
    return ast.parse(STUB.read_text(encoding="utf-8"), filename=str(STUB))


def decorators(fn):
    return {ast.unparse(d) for d in fn.decorator_list}


def stub_params(fn):
    a = fn.args
    args = a.posonlyargs + a.args
    defaults = [None] * (len(args) - len(a.defaults)) + list(a.defaults)
    pairs = list(zip(args, defaults)) + list(zip(a.kwonlyargs, a.kw_defaults))
    pairs = [(arg.arg, d) for arg, d in pairs if arg.arg != "self"]
    return [n for n, _ in pairs], {n: d for n, d in pairs}


def stub_members(cls_node):
    """{name: ('method'|'static'|'property', node, settable)} of a class in the stub."""
    out = {}
    for node in cls_node.body:
        if isinstance(node, ast.FunctionDef):
            decs = decorators(node)
            if any(d.endswith(".setter") for d in decs):
                out[node.name] = ("property", out[node.name][1], True)
            elif "property" in decs:
                out[node.name] = ("property", node, False)
            elif "staticmethod" in decs:
                out[node.name] = ("static", node, False)
            else:
                out[node.name] = ("method", node, False)
        elif isinstance(node, ast.AnnAssign):
            out[node.target.id] = ("property", node, True)
    return out


def stub_top_level():
    """The stub's public names (a private one, such as a typing Protocol, exists only for the type checker)."""
    out = {}
    for node in stub_tree().body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            out[node.name] = node
        elif isinstance(node, ast.AnnAssign):
            out[node.target.id] = node
    return {k: v for k, v in out.items() if not k.startswith("_")}


def public_names():
    return {n for n in dir(_core) if not n.startswith("_")}


def runtime_members(cls):
    """Members the binding defines on this class itself."""
    out = {}
    for k, v in vars(cls).items():
        if k in PYBIND_INTERNAL or (k.startswith("_") and k != "__init__"):
            continue
        if k == "__init__" and not (getattr(v, "__doc__", "") or "").startswith("__init__("):
            continue  # no constructor bound (object's slot wrapper)
        out[k] = v
    return out


# --- the tests -----------------------------------------------------------------------------------------------------

def test_stub_and_module_have_the_same_public_names():
    stub = set(stub_top_level())
    assert sorted(public_names() - stub) == [], "in saucepan._core but not in _core.pyi"
    assert sorted(stub - public_names()) == [], "in _core.pyi but not in saucepan._core"


def test_constants_have_their_types():
    for name, node in stub_top_level().items():
        if isinstance(node, ast.AnnAssign):
            assert ast.unparse(node.annotation) == type(getattr(_core, name)).__name__, name


def test_classes_have_the_bases_and_members_of_the_bindings():
    for name, node in stub_top_level().items():
        if not isinstance(node, ast.ClassDef):
            continue
        cls = getattr(_core, name)
        assert inspect.isclass(cls), f"{name} is a class in the stub only"
        base = cls.__bases__[0].__name__
        want = [] if base == "pybind11_object" else [base]
        assert [ast.unparse(b) for b in node.bases] == want, f"{name}: bases"
        if issubclass(cls, BaseException):
            continue
        have, run = stub_members(node), runtime_members(cls)
        assert sorted(set(run) - set(have)) == [], f"{name}: members missing from the stub"
        assert sorted(set(have) - set(run)) == [], f"{name}: members the module lacks"
        for k, v in run.items():
            kind, _, settable = have[k]
            if isinstance(v, property):
                assert kind == "property", f"{name}.{k} is a property"
                assert settable == (v.fset is not None), f"{name}.{k}: settable in one only"
            elif isinstance(v, staticmethod):
                assert kind == "static", f"{name}.{k} is a static method"
            else:
                assert kind == "method", f"{name}.{k} is a method"


def check_params(qualname, runtime_obj, name, fn_node):
    sigs = runtime_signatures(runtime_obj, name)
    names, defaults = stub_params(fn_node)
    match = [s for s in sigs if s[0] == names]
    assert match, f"{qualname}: the stub's parameters {names} are not pybind11's {[s[0] for s in sigs]}"
    run_defaults = match[0][1]
    for p in names:
        d = defaults[p]
        if run_defaults[p] is None:
            # a required argument after defaulted ones has the placeholder default '...' in the stub
            assert d is None or (isinstance(d, ast.Constant) and d.value is Ellipsis), f"{qualname}({p}): no default"
        else:
            assert d is not None, f"{qualname}({p}): pybind11 has the default {run_defaults[p]}"
            want, got = literal(run_defaults[p]), literal(ast.unparse(d))
            assert got == want, f"{qualname}({p}): default {got!r} in the stub, {want!r} in the module"


def test_functions_and_methods_have_pybind11s_parameters():
    checked = 0
    for name, node in stub_top_level().items():
        obj = getattr(_core, name)
        if isinstance(node, ast.FunctionDef):
            check_params(name, obj, name, node)
            checked += 1
        elif isinstance(node, ast.ClassDef) and not issubclass(obj, BaseException):
            run = runtime_members(obj)
            for k, (kind, fn, _) in stub_members(node).items():
                if kind in ("method", "static"):
                    check_params(f"{name}.{k}", getattr(obj, k), k, fn)
                    checked += 1
    assert checked > 40


def test_the_stub_parser_sees_a_wrong_parameter_name():
    """The check above is not vacuous: a renamed parameter fails it."""
    fn = ast.parse("def relax_excess_stress(x0: float, a: float, viscosity: float, h: float, guess: float = -1.0)"
                   " -> float: ...").body[0]
    with pytest.raises(AssertionError, match="not pybind11's"):
        check_params("relax_excess_stress", _core.relax_excess_stress, "relax_excess_stress", fn)
    fn = ast.parse("def relax_excess_stress(x0, a, eta, h, guess=1.0): ...").body[0]
    with pytest.raises(AssertionError, match="default"):
        check_params("relax_excess_stress", _core.relax_excess_stress, "relax_excess_stress", fn)


def test_the_stub_ships_with_the_package():
    """The wheel packages python/saucepan whole, so the stub and the PEP 561 marker ship beside _core."""
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    sk = cfg["tool"]["scikit-build"]
    assert STUB.parent.relative_to(ROOT).as_posix() in sk["wheel"]["packages"]
    excluded = sk.get("wheel", {}).get("exclude", []) + sk.get("sdist", {}).get("exclude", [])
    assert not any(re.search(r"pyi|py\.typed", e) for e in excluded), excluded
    assert (STUB.parent / "py.typed").is_file()
    compile(STUB.read_text(encoding="utf-8"), str(STUB), "exec")  # the stub is valid Python
