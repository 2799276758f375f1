"""The package's layers: no module imports one of a higher layer at import time, and no import cycles.

arm state -> controller laws -> substep loop -> Brax envs -> training -> command line (README, "Layout"). The
package face ``mjx_ctrl`` (imported by every module for its XLA flags) is not a layer. Imports inside
functions (conveniences such as ``models.panda_arms`` building :class:`mjx_ctrl.Arm` objects) run after the
package has loaded and are not checked.
"""

import ast
import os

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PKG = os.path.join(REPO, "mjx_ctrl")

# Lowest first; a module may import modules of its own or a lower layer.
LAYERS = [
    ("foundation", ["_xla_cpu", "_quiet_import", "gc_thresholds", "progress", "linalg", "rotations", "models", "mjwarp_split", "mjwarp",
                    "mjwarp_precompile"]),
    ("arm state", ["arm", "wrench", "states", "interpolators", "compat"]),
    ("controller laws", ["base", "controllers", "factory"]),
    ("substep loop", ["adjoint", "constraint_solve", "sim", "differentiable", "sharding"]),
    ("Brax envs", ["envs"]),
    ("training", ["training", "train"]),
    ("command line", ["cli"]),
]


def _modules():
    out = {}
    for root, _, files in os.walk(PKG):
        for f in files:
            if f.endswith(".py"):
                path = os.path.join(root, f)
                name = os.path.relpath(path, REPO)[:-3].replace(os.sep, ".")
                out[name[: -len(".__init__")] if name.endswith(".__init__") else name] = path
    return out


def _layer(mod):
    top = mod.split(".")[1] if mod.count(".") else None
    for rank, (_, members) in enumerate(LAYERS):
        if top in members:
            return rank
    raise AssertionError(f"{mod}: in no layer of tests/test_layers.py; add it where it belongs")


def _import_time_edges(mods):
    edges = {}
    for mod, path in mods.items():
        tree = ast.parse(open(path, encoding="utf-8").read())
        pkg = mod if path.endswith("__init__.py") else mod.rsplit(".", 1)[0]
        targets = set()
        for node in tree.body:  # module level only (also inside top-level if/try blocks)
            for n in ast.walk(node) if not isinstance(node, (ast.FunctionDef, ast.ClassDef)) else ():
                if isinstance(n, ast.Import):
                    targets |= {a.name for a in n.names}
                elif isinstance(n, ast.ImportFrom):
                    base = n.module or ""
                    if n.level:
                        parts = pkg.split(".")
                        base = ".".join(parts[: len(parts) - n.level + 1] + ([n.module] if n.module else []))
                    for a in n.names:  # `from pkg import sub` imports the submodule
                        targets.add(f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base)
        edges[mod] = {t for t in targets if t in mods and t != "mjx_ctrl" and t != mod}
    return edges


def test_every_module_has_a_layer_and_imports_only_downwards():
    mods = _modules()
    edges = _import_time_edges(mods)
    assert "mjx_ctrl.sim" in edges and "mjx_ctrl.arm" in edges["mjx_ctrl.controllers.osc"]  # the parse sees imports
    bad = [f"{m} ({LAYERS[_layer(m)][0]}) imports {t} ({LAYERS[_layer(t)][0]})"
           for m, ts in edges.items() if m != "mjx_ctrl" for t in ts if _layer(t) > _layer(m)]
    assert not bad, "\n".join(bad)


def test_no_import_cycles():
    edges = _import_time_edges(_modules())
    edges.pop("mjx_ctrl")
    state, stack = {}, []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in sorted(edges.get(m, ())):
            if state.get(t) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(t):] + [t]))
            if t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m)
