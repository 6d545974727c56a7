"""Architecture rules of issues 12 and 26, checked on the source with ``ast``.

(a) No import cycle among the package's modules. Every import counts: at
    module level and inside functions (lazy imports); only imports under
    ``if TYPE_CHECKING:`` are left out (they never run).
(b) No private name (``_x``) imported across modules, except from a
    package-internal module whose own name starts with ``_`` (``_arrays``,
    ``_validation``, ...) or a ``_`` submodule itself; and such a
    package-internal module is imported only from inside its own package
    (``control._kernel`` from ``beamavc.control.*`` only).
(c) Layer rules: the former cycles stay broken (no path back), ``defaults``
    imports nothing, the study schema knows nothing of argparse, and the
    control and simulation layer keeps one discretisation, one stability
    module and one closed-loop assembly.
(d) The layer order (issue 26): every top-level component of the package
    belongs to one layer of :data:`LAYERS` and imports (lazy imports
    included) only from its own layer or lower ones.
(e) No private member (``obj._x``) of another module is accessed: a private
    attribute is used only in the module that defines it (allow-list
    :data:`PRIVATE_ACCESS`, each entry justified).
(f) The model protocol is complete: outside the model implementations, a
    structural model (a parameter named ``model`` or annotated
    ``StructuralModel``, or a loop's ``.model``) is used only through the
    members of :class:`~beamavc.models.protocol.StructuralModel` and the optional
    hooks (:class:`~beamavc.models.protocol.PhysicalParameters`,
    :class:`~beamavc.models.protocol.ExactStiffness`), by attribute or by
    ``getattr``/``hasattr``; model-kind-specific code first narrows the
    kind (``isinstance``, ``type(...)``, an ``is_<kind>`` predicate).
    Allow-list :data:`MODEL_MEMBER_ALLOWED`, each entry justified.
(g) The matrix exponential is taken in :mod:`beamavc.lti.discretise` only, and the
    map from discrete poles to continuous ones (``log(z) / Ts``: z to s, the
    growth rate of a sampled system) in :mod:`beamavc.lti.stability` only.
(h) Import cost: ``beamavc modes -N 5`` imports only what it needs
    (:data:`MODES_COMMAND_MUST_NOT_IMPORT` stays out of ``sys.modules``).

Cycles and private imports that other helpers of the redesign still have
to remove are listed in the allow-lists below, each with its owner; the
lists may only shrink. The model layer (``_arrays`` ... ``frf``) has none.
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from functools import cache, lru_cache
from pathlib import Path

PACKAGE = "beamavc"
ROOT = Path(__file__).resolve().parents[1] / "src" / PACKAGE

#: the model layer (issue 12, part R1): never in a cycle, no allow-list entry
MODEL_LAYER = {
    "beamavc._arrays", "beamavc._validation", "beamavc.models.beam", "beamavc.models.damping",
    "beamavc.models.continuum", "beamavc.models.modal", "beamavc.models.protocol",
    "beamavc.models.lumped", "beamavc.models.fe_beam", "beamavc.models.matrix",
    "beamavc.models.guards", "beamavc.lti.statespace", "beamavc.lti.plant",
    "beamavc.lti.second_order", "beamavc.lti.zeros", "beamavc.lti.frf",
    "beamavc.models.positions", "beamavc.metrics", "beamavc.tables",
}

def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _resolve(importer: str, module: str | None, level: int) -> str:
    if level == 0:
        return module or ""
    base = importer.split(".") if _is_package(importer) else importer.split(".")[:-1]
    base = base[:len(base) - (level - 1)]
    return ".".join(base + ([module] if module else []))


@cache
def _tree(name: str) -> ast.AST:
    """The parsed source of module ``name`` (cached: the rules walk every module)."""
    return ast.parse(MODULES[name].read_text(encoding="utf-8"))


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            t = node.test
            if (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or \
                    (isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING"):
                for sub in node.body:
                    skip.update(id(n) for n in ast.walk(sub))
    return skip


def _imports(name: str):
    """Yield (target module, imported name or None) for every intra-package import."""
    tree = _tree(name)
    skip = _type_checking_nodes(tree)
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == PACKAGE and alias.name in MODULES:
                    yield alias.name, None
        elif isinstance(node, ast.ImportFrom):
            source = _resolve(name, node.module, node.level)
            if source.split(".")[0] != PACKAGE:
                continue
            for alias in node.names:
                sub = f"{source}.{alias.name}"
                if sub in MODULES:                  # `from . import guards`: a module
                    yield sub, None
                elif source in MODULES:
                    yield source, alias.name


@lru_cache(maxsize=1)
def _graph() -> dict[str, set[str]]:
    return {m: {t for t, _ in _imports(m) if t != m} for m in MODULES}


def _cycles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(frozenset(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_parser_sees_the_package():
    assert "beamavc.models.protocol" in MODULES and "beamavc.control.loop" in MODULES
    g = _graph()
    assert "beamavc.models.modal" in g["beamavc.models.lumped"]         # module-level import
    assert "beamavc.models.continuum" in g["beamavc.models.guards"]     # inside a function
    assert "beamavc.models.fe_beam" not in g["beamavc"]                      # TYPE_CHECKING only
    assert "beamavc.lti.stability" in g["beamavc.models.guards"]             # inside a function
    assert "beamavc.control.closed_loop" in g["beamavc.simulation._plant"]
    assert "beamavc.control.loop" in g["beamavc.simulation._inputs"]  # inside a function
    assert "beamavc.study" in g["beamavc.cli._options"]           # inside model_from_args
    assert "beamavc.plots.frf" in g["beamavc.lti.frf"]                # inside .plot()


def test_cycle_finder_on_a_known_graph():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": {"e"}}
    assert _cycles(g) == [frozenset("abc")]


def test_no_import_cycle():
    # counting imports inside functions: the package's import graph is acyclic
    found = [sorted(c) for c in _cycles(_graph())]
    assert found == [], f"import cycles: {found}"


@lru_cache(maxsize=1)
def _private_imports() -> tuple:
    return tuple(_find_private_imports())


def _find_private_imports():
    for name in MODULES:
        for source, imported in _imports(name):
            if imported is None or not imported.startswith("_") or imported.startswith("__"):
                continue
            if source.rsplit(".", 1)[-1].startswith("_"):
                continue                                  # package-internal module
            yield name, source, imported


def test_no_private_name_imported_across_modules():
    # a private name is imported only from a package-internal (_-prefixed) module
    found = sorted(set(_private_imports()))
    assert found == [], f"private names imported across modules: {found}"


# ------------------------------------------------------------------ layer rules
#: the control and simulation layer, where the one-implementation rules hold
CONTROL_AREA = {m for m in MODULES if m.startswith(("beamavc.control", "beamavc.simulation"))} | {
    "beamavc.lti.stability", "beamavc.lti.discretise"}


def _reachable(start: str, graph: dict[str, set[str]]) -> set[str]:
    seen, todo = set(), [start]
    while todo:
        v = todo.pop()
        for w in graph.get(v, ()):
            if w not in seen:
                seen.add(w)
                todo.append(w)
    return seen


def test_the_former_cycles_are_gone():
    g = _graph()
    assert "beamavc.control.analysis.structural" not in _reachable("beamavc.control.controllers", g)
    assert "beamavc.simulation.core" not in _reachable("beamavc.simulation.actuator", g)
    # issue 12: reproduce <-> _reproduce_steps and frf <-> plots.frf
    for a, b in [("beamavc.paper.reproduce", "beamavc.paper.steps"),
                 ("beamavc.lti.frf", "beamavc.plots.frf")]:
        assert not (b in g[a] and a in g[b]), (a, b)


def test_defaults_imports_nothing():
    tree = ast.parse(MODULES["beamavc.defaults"].read_text(encoding="utf-8"))
    imported = [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))]
    assert [getattr(n, "module", None) for n in imported] == ["__future__"]


#: modules ``beamavc modes -N 5`` must not import (issue 28 item 3): the command needs
#: numpy only (the dense eigen-solve of a lumped model is numpy's; importing any of
#: scipy costs ~0.2 s, its array-API layer loads numpy.testing, f2py, ...); root finding,
#: iterative solvers, signal/ODE tools, plotting, control and the studies are for other
#: commands
MODES_COMMAND_MUST_NOT_IMPORT = (
    "scipy", "matplotlib", "pandas", "bokeh",
    "control", "mpmath", "beamavc.control", "beamavc.simulation", "beamavc.analyses",
    "beamavc.plots", "beamavc.lti.statespace", "beamavc.lti.frf",
)


def test_the_modes_command_imports_only_what_it_needs():
    # (h) import cost, checked by what is imported (not by a timing): a fresh interpreter
    # runs the command and lists the forbidden modules (or their submodules) it loaded
    code = ("import contextlib, io, sys\n"
            "from beamavc.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    rc = main(['modes', '-N', '5'])\n"
            f"bad = {MODES_COMMAND_MUST_NOT_IMPORT!r}\n"
            "print(rc, sorted(m for m in sys.modules if any(m == b or m.startswith(b + '.')"
            " for b in bad)))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       check=True, env=dict(os.environ, PYTHONPATH=os.pathsep.join(
                           [str(ROOT.parent), os.environ.get("PYTHONPATH", "")])))
    assert r.stdout.split(None, 1) == ["0", "[]\n"], r.stdout + r.stderr


def test_the_schema_knows_nothing_of_argparse():
    from dataclasses import fields

    from beamavc.study import Key

    assert not any(t.startswith("beamavc.cli") for t in _graph()["beamavc.study"])
    tree = ast.parse(MODULES["beamavc.study"].read_text(encoding="utf-8"))
    mods = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert "argparse" not in mods
    assert {f.name for f in fields(Key)}.isdisjoint({"dests", "dest_group"})


def _defined_functions(name: str) -> set[str]:
    tree = _tree(name)
    return {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}


def test_one_discretisation_one_stability_one_assembly():
    for m in CONTROL_AREA - {"beamavc.lti.discretise"}:
        assert not {"zoh", "zoh_modal", "tustin", "discretise", "zoh_foh"} & \
            _defined_functions(m), m
    for m in CONTROL_AREA - {"beamavc.lti.stability"}:
        assert not {"z_to_s", "growth_rate", "_growth", "_is_unstable",
                    "_is_stable"} & _defined_functions(m), m
    for m in CONTROL_AREA - {"beamavc.control.closed_loop"}:
        assert not {"interconnect", "_close_continuous"} & _defined_functions(m), m
    # the simulation's sampled loop and the control kernel call the one assembly
    for m in ("beamavc.control._kernel", "beamavc.simulation._plant"):
        assert "beamavc.control.closed_loop" in _graph()[m]


def test_simulation_core_is_split():
    lines = MODULES["beamavc.simulation.core"].read_text(encoding="utf-8").count("\n")
    assert lines < 250


# ------------------------------------------------------------------ (b) private modules
def test_package_internal_modules_stay_in_their_package():
    # beamavc.control._kernel may be imported by beamavc.control.* only, beamavc.io.files by all
    found = []
    for name in MODULES:
        for source, _ in _imports(name):
            parts = source.split(".")
            for i, p in enumerate(parts):
                if p.startswith("_") and not p.startswith("__"):
                    package = ".".join(parts[:i])
                    if not (name == package or name.startswith(package + ".")):
                        found.append((name, source))
                    break
    assert sorted(set(found)) == [], f"package-internal modules imported from outside: {found}"


# ------------------------------------------------------------------ (d) layer order
#: the layers, lowest first: a component imports from its own layer or lower ones only
LAYERS = (
    ("foundation", {"_arrays", "_validation", "_display", "_memory", "_signals", "io.files",
                    "io.matrix_market", "_banded", "_blas", "_pool", "_lazy", "_moved",
                    "defaults", "progress", "metrics", "tables"}),
    # plotting takes plain data (duck-typed results): any layer may import it lazily
    ("plots", {"plots"}),
    ("structures and models", {"models", "structures", "lti.stability"}),
    ("transducers", {"transducers"}),
    ("plants", {"lti", "io"}),
    ("control", {"control"}),
    ("simulation", {"simulation"}),
    # controllers exported as embedded code, checked on the loop (issue 29)
    ("embedded", {"embedded"}),
    ("applications", {"measured", "analyses", "study", "paper"}),
    ("app", {"app"}),
    ("command line", {"cli", "__main__"}),
)
#: a component is a top-level module or package of beamavc, or one module of a package
#: that sits in a lower layer than its package (``lti.stability``: the one stability
#: test, which the models' validity checks use)
_SPLIT = {c for _, comps in LAYERS for c in comps if "." in c}


def _component(module: str) -> str | None:
    """``beamavc.control.loop`` -> 'control', ``beamavc.lti.stability`` -> 'lti.stability'
    (see :data:`_SPLIT`); None for the package root ``beamavc``."""
    parts = module.split(".")
    if len(parts) > 2 and f"{parts[1]}.{parts[2]}" in _SPLIT:
        return f"{parts[1]}.{parts[2]}"
    return parts[1] if len(parts) > 1 else None


def _layer_violations(graph: dict[str, set[str]], layers=LAYERS) -> list[tuple[str, str]]:
    rank = {c: i for i, (_, comps) in enumerate(layers) for c in comps}
    out = []
    for a in sorted(graph):
        for b in sorted(graph[a]):
            ca, cb = _component(a), _component(b)
            # the root package (lazy exports, __version__) sits above every layer and is
            # imported by Python before any submodule anyway
            if ca is not None and cb is not None and rank[cb] > rank[ca]:
                out.append((a, b))
    return out


def test_every_component_has_a_layer():
    assigned = {c for _, comps in LAYERS for c in comps}
    components = {_component(m) for m in MODULES} - {None}
    assert components - assigned == set(), "components without a layer"
    assert assigned - components == set(), "layers name components that do not exist"


def test_layer_checker_on_a_known_graph():
    layers = (("low", {"a"}), ("high", {"b"}))
    g = {"beamavc.a.x": set(), "beamavc.b.y": {"beamavc.a.x"}}
    assert _layer_violations(g, layers) == []
    g["beamavc.a.x"] = {"beamavc.b.y"}
    assert _layer_violations(g, layers) == [("beamavc.a.x", "beamavc.b.y")]


def test_lower_layers_never_import_higher_ones():
    # lazy imports inside functions count (the graph has them): e.g. a model module that
    # imported beamavc.control inside a method would be a violation
    found = _layer_violations(_graph())
    assert found == [], f"imports from a higher layer: {found}"


# ------------------------------------------------------------------ (e) private members
#: (module, private attribute) accessed although defined elsewhere, with the reason
PRIVATE_ACCESS = {
    # the standard library's documented underscore API
    ("beamavc.cli", "_exit"): "os._exit: the documented exit without clean-up (forked child)",
    ("beamavc._pool", "_exit"): "os._exit in a forked worker (documented)",
    ("beamavc.control.loop", "_replace"): "NamedTuple._replace (documented API)",
    ("beamavc.app._page", "_property_values"): "bokeh: the one way to set a property "
                                               "without a change event (documented there)",
}
#: argparse has no public API to walk a parser's actions and groups; the command line
#: (``beamavc.cli``) needs them for 'did you mean', the --config mapping and the help layout
ARGPARSE_INTERNALS = {"_actions", "_action_groups", "_group_actions", "_defaults",
                      "_SubParsersAction", "_AppendAction", "_StoreAction"}


def _defined_private_names(tree: ast.AST) -> set[str]:
    """Private names a module defines: functions, classes, assignments, attributes it sets,
    fields and ``object.__setattr__(self, "_x", ...)`` strings."""
    out = set()
    for n in ast.walk(tree):
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out.add(n.name)
        elif isinstance(n, ast.Attribute) and isinstance(n.ctx, ast.Store):
            out.add(n.attr)
        elif isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store):
            out.add(n.id)
        elif isinstance(n, ast.alias):
            out.add(n.asname or n.name.split(".")[-1])
        elif isinstance(n, ast.Constant) and isinstance(n.value, str):
            out.add(n.value)
    return out


def _internal_module_aliases(name: str, tree: ast.AST) -> set[str]:
    """Names bound to a package-internal module of ``name``'s own package (``from . import
    _options``): their members are the package's own (rule b)."""
    out = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.ImportFrom):
            source = _resolve(name, n.module, n.level)
            for a in n.names:
                if a.name.startswith("_") and f"{source}.{a.name}" in MODULES:
                    out.add(a.asname or a.name)
    return out


@lru_cache(maxsize=1)
def _private_accesses() -> tuple:
    return tuple(_find_private_accesses())


def _find_private_accesses():
    for name in MODULES:
        tree = _tree(name)
        own = _defined_private_names(tree)
        internal = _internal_module_aliases(name, tree)
        for n in ast.walk(tree):
            if not (isinstance(n, ast.Attribute) and n.attr.startswith("_")
                    and not n.attr.startswith("__")):
                continue
            if n.attr in own:
                continue
            if isinstance(n.value, ast.Name) and n.value.id in internal:
                continue
            yield name, n.attr, n.lineno


def test_no_private_member_accessed_across_modules():
    found = sorted({(m, a) for m, a, _ in _private_accesses()
                    if not (a in ARGPARSE_INTERNALS and m.startswith("beamavc.cli"))}
                   - set(PRIVATE_ACCESS))
    assert found == [], f"private members of other modules accessed: {found}"
    # an entry that no longer matches anything must go (the list may only shrink)
    assert set(PRIVATE_ACCESS) - {(m, a) for m, a, _ in _private_accesses()} == set()


def test_no_module_outside_control_reaches_into_a_loop_kernel():
    # FeedbackLoop.kernel is the internal algebra (control._kernel.Kernel): the sweep and
    # everything else outside beamavc.control use the loop's public methods
    found = []
    for name in MODULES:
        if name.startswith("beamavc.control"):
            continue
        for n in ast.walk(_tree(name)):
            if isinstance(n, ast.Attribute) and n.attr == "kernel":
                found.append((name, n.lineno))
    assert found == [], f"a loop's internal kernel used outside control: {found}"


# ------------------------------------------------------------------ (f) model protocol
#: modules that implement models (their own members are theirs to use)
MODEL_IMPLEMENTATIONS = {
    "beamavc.models.protocol", "beamavc.models.modal", "beamavc.models.lumped",
    "beamavc.models.fe_beam", "beamavc.models.fe_structure", "beamavc.models.matrix",
    "beamavc.models.build", "beamavc.measured.modal_model",
} | {m for m in MODULES if m.startswith("beamavc.transducers")}

#: (module, member) a consumer uses although it is not in the protocol, with the reason
MODEL_MEMBER_ALLOWED = {
    ("beamavc.cli.modes", "n_elements"): "beamavc modes reports the discretisation of the "
                                         "beam model it built (LumpedBeam/FEBeam/FEStructure)",
    ("beamavc.cli.modes", "mass_model"): "as n_elements: the beam model's mass model",
    ("beamavc.cli.modes", "eta"): "as n_elements: the lumped model's stiffness factor",
    ("beamavc.plots.measured", "response"): "'model' is a model FRF there, not a structure",
}


def _protocol_members() -> set[str]:
    from beamavc.models.protocol import ExactStiffness, PhysicalParameters, StructuralModel

    hooks = {m for p in (PhysicalParameters, ExactStiffness) for m in vars(p)
             if not m.startswith("_")}
    return set(StructuralModel._static_members) | hooks


def _narrows(func: ast.AST, var: str) -> bool:
    """Whether ``func`` tests the kind of ``var``: isinstance(var, ..), type(var), is_x(var)."""
    for n in ast.walk(func):
        if isinstance(n, ast.Call) and n.args and isinstance(n.args[0], ast.Name) \
                and n.args[0].id == var:
            f = n.func
            fname = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) \
                else ""
            if fname in ("isinstance", "type") or fname.startswith("is_"):
                return True
    return False


def _model_names(func) -> set[str]:
    args = func.args.posonlyargs + func.args.args + func.args.kwonlyargs
    names = {a.arg for a in args if a.arg == "model" or (
        a.annotation is not None and "StructuralModel" in ast.unparse(a.annotation))}
    for n in ast.walk(func):      # m = self.loop.model, model = loop.model
        if isinstance(n, ast.Assign) and len(n.targets) == 1 \
                and isinstance(n.targets[0], ast.Name) and isinstance(n.value, ast.Attribute) \
                and n.value.attr == "model" and ast.unparse(n.value.value).endswith("loop"):
            names.add(n.targets[0].id)
    return names


def _model_member_uses(tree: ast.AST):
    """(member, line) of every non-protocol member used on a model in ``tree``."""
    proto = _protocol_members()
    for func in ast.walk(tree):
        if not isinstance(func, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        names = {v for v in _model_names(func) if not _narrows(func, v)}
        if not names:
            continue
        for n in ast.walk(func):
            member = None
            if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) \
                    and n.value.id in names:
                member = n.attr
            elif isinstance(n, ast.Call) and isinstance(n.func, ast.Name) \
                    and n.func.id in ("getattr", "hasattr") and len(n.args) >= 2 \
                    and isinstance(n.args[0], ast.Name) and n.args[0].id in names \
                    and isinstance(n.args[1], ast.Constant):
                member = n.args[1].value
            if member is not None and member not in proto and not member.startswith("__"):
                yield member, n.lineno


def test_model_member_scanner_on_known_code():
    code = (
        "def a(model):\n    return model.modes(3), model.gravity_load()\n"
        "def b(model):\n    return model.beam.length\n"
        "def c(self):\n    m = self.loop.model\n    return getattr(m, 'structure', None)\n"
        "def d(model):\n    if isinstance(model, X):\n        return model.n_elements\n"
        "def e(x: 'StructuralModel'):\n    return hasattr(x, 'eta')\n")
    found = sorted(_model_member_uses(ast.parse(code)))
    assert found == [("beam", 4), ("eta", 12), ("structure", 7)]


def test_consumers_use_models_through_the_protocol():
    # e.g. control/robust.py read model.beam, simulation called gravity_load (not in it)
    used = {(name, member) for name in MODULES if name not in MODEL_IMPLEMENTATIONS
            for member, _ in _model_member_uses(_tree(name))}
    found = sorted(used - set(MODEL_MEMBER_ALLOWED))
    assert found == [], f"model members used outside the protocol: {found}"
    assert set(MODEL_MEMBER_ALLOWED) - used == set()     # the list may only shrink


def test_every_model_kind_implements_the_whole_protocol():
    import numpy as np

    from beamavc.measured.modal_model import ModalModel
    from beamavc.models.beam import Beam
    from beamavc.models.fe_beam import FEBeam
    from beamavc.models.fe_structure import FEStructure
    from beamavc.models.lumped import LumpedBeam
    from beamavc.models.matrix import MatrixModel
    from beamavc.models.protocol import StructuralModel
    from beamavc.models.structure import Structure

    kinds = [LumpedBeam(n_elements=3), FEBeam(n_elements=3),
             FEStructure(Structure.from_beam(Beam()), n_elements=3),
             MatrixModel(np.eye(2), np.eye(2)),
             ModalModel([1.0], [0.01], np.ones((1, 1)), points=((1, 3),))]
    for m in kinds:
        missing = [a for a in StructuralModel._static_members if not hasattr(type(m), a)
                   and a not in vars(m)]
        assert missing == [], (type(m).__name__, missing)


# ------------------------------------------------------------------ (g) one exponential
#: modules that still take a matrix exponential outside discretise, with the reason
EXPM_ALLOWED: dict[str, str] = {}


def test_the_matrix_exponential_is_taken_in_discretise_only():
    found = set()
    for name in MODULES:
        for n in ast.walk(_tree(name)):
            if isinstance(n, ast.Call):
                f = n.func
                fname = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
                if fname == "expm":
                    found.add(name)
    assert found - {"beamavc.lti.discretise"} - set(EXPM_ALLOWED) == set(), found
    assert set(EXPM_ALLOWED) <= found            # the list may only shrink


def _is_sample_time(node: ast.AST) -> bool:
    name = node.id if isinstance(node, ast.Name) else node.attr \
        if isinstance(node, ast.Attribute) else ""
    return name in ("Ts", "ts", "dt") or name.endswith("sample_time")


def _log_over_sample_time(tree: ast.AST):
    for n in ast.walk(tree):
        if isinstance(n, ast.BinOp) and isinstance(n.op, ast.Div) \
                and isinstance(n.left, ast.Call) and _is_sample_time(n.right):
            f = n.left.func
            if (f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")) == "log":
                yield n.lineno


def test_z_to_s_is_the_stability_modules():
    # e.g. the spillover verdict's own np.log(lam) / Ts (no guard for the delay pole z = 0)
    code = "def f(lam, Ts, loop):\n    return np.log(lam) / Ts, cmath.log(z) / loop.sample_time\n"
    assert list(_log_over_sample_time(ast.parse(code))) == [2, 2]
    found = {name for name in MODULES if any(_log_over_sample_time(_tree(name)))}
    assert found <= {"beamavc.lti.stability"}, found


# ------------------------------------------------------------------ (h) layout (issue 27)
def _docs_layer_table() -> dict[str, set[str]]:
    """layer -> components, from the first table of docs/architecture.md."""
    text = (ROOT.parents[1] / "docs" / "architecture.md").read_text(encoding="utf-8")
    lines = text.split("## Layers", 1)[1].splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("| "))
    rows = [ln for ln in lines[start:]]
    rows = rows[:next((i for i, ln in enumerate(rows) if not ln.startswith("|")), len(rows))]
    out = {}
    for row in rows[2:]:  # after the header and its rule
        layer, components = (c.strip() for c in row.strip("|").split("|")[:2])
        depth, top = 0, []
        for ch in components:   # drop the parenthesised details: (`protocol`, ...)
            depth += (ch == "(") - (ch == ")")
            if depth == 0 and ch != ")":
                top.append(ch)
        out[layer] = set(re.findall(r"`([\w.]+)`", "".join(top)))
    return out


def test_docs_layer_table_is_the_layers():
    assert _docs_layer_table() == {layer: comps for layer, comps in LAYERS}


def _one_edit_apart(a: str, b: str) -> bool:
    if a == b or abs(len(a) - len(b)) > 1:
        return False
    if len(a) == len(b):
        return sum(x != y for x, y in zip(a, b)) == 1
    short, long_ = sorted((a, b), key=len)
    return any(long_[:i] + long_[i + 1:] == short for i in range(len(long_)))


def test_one_edit_checker():
    assert _one_edit_apart("model", "models") and _one_edit_apart("_io", "io")
    assert _one_edit_apart("plant", "plane") and not _one_edit_apart("plant", "plants_x")
    assert not _one_edit_apart("lti", "lti")


def test_no_sibling_modules_one_letter_apart():
    # model.py next to models.py was the confusion of issue 27: no such pairs anywhere
    found = []
    for folder in [ROOT, *(p for p in ROOT.rglob("*") if (p / "__init__.py").is_file())]:
        names = sorted({p.stem for p in folder.glob("*.py") if p.stem != "__init__"}
                       | {p.name for p in folder.iterdir() if (p / "__init__.py").is_file()})
        found += [(str(folder.relative_to(ROOT)), a, b) for i, a in enumerate(names)
                  for b in names[i + 1:] if _one_edit_apart(a, b)]
    assert found == []


def test_no_module_over_1000_lines():
    long_ = {m: n for m, p in MODULES.items()
             if (n := p.read_text(encoding="utf-8").count("\n")) > 1000}
    assert long_ == {}


def test_tests_mirror_the_packages():
    # a test folder is named after a package of beamavc (tests/control/analysis ->
    # beamavc.control.analysis); cross-cutting tests live in tests/ itself
    tests = ROOT.parents[1] / "tests"
    folders = {p.relative_to(tests) for p in tests.rglob("*") if p.is_dir()
               and p.name != "__pycache__" and any(p.glob("test_*.py"))}
    assert folders and all((ROOT / f / "__init__.py").is_file() for f in folders), folders
