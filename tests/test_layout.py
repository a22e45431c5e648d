"""Three audiences, dependencies pointing one way: the library (``torchrl_csac``) imports torch,
torchrl and tensordict; the recipe's application (``csac_recipe``, ``recipes/``) uses the
library, never the reverse; neither imports the study (``study/``), which is not installed."""
import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "torchrl_csac"
RECIPE = ROOT / "csac_recipe"
#: What a library module may import when it is imported: the TorchRL stack and NumPy.
LIBRARY_DEPENDENCIES = {"torch", "torchrl", "tensordict", "numpy", "torchrl_csac"}
#: What a recipe module may import when it is imported: the library, and the `recipes` extra.
RECIPE_DEPENDENCIES = LIBRARY_DEPENDENCIES | {"csac_recipe", "hydra", "omegaconf", "pydantic", "tqdm", "gymnasium"}
#: Env builders that need their extra (``pip install "torchrl_csac[robots]"``) at import.
EXTRA_DEPENDENCIES = {"robots.py": {"gymnasium"}}


def _library_modules() -> list[Path]:
    return list(PACKAGE.rglob("*.py"))


def _top_level_imports(path: Path) -> set[str]:
    """The distributions a module imports when it is imported (module-level, absolute imports)."""
    roots = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.Import):
            roots.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            roots.add(node.module.split(".")[0])
    return roots - set(sys.stdlib_module_names)


def _imported_modules(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def test_library_modules_import_only_torch_torchrl_tensordict_and_numpy():
    offenders = {}
    for path in _library_modules():
        allowed = LIBRARY_DEPENDENCIES | EXTRA_DEPENDENCIES.get(path.name, set())
        extra = _top_level_imports(path) - allowed
        if extra:
            offenders[str(path.relative_to(PACKAGE))] = sorted(extra)
    assert not offenders


def test_recipe_modules_import_only_the_library_and_the_recipes_extra():
    offenders = {str(p.relative_to(RECIPE)): sorted(_top_level_imports(p) - RECIPE_DEPENDENCIES)
                 for p in RECIPE.rglob("*.py")}
    assert not {k: v for k, v in offenders.items() if v}


def test_the_recipes_extra_installs_what_the_recipe_imports():
    import re
    from importlib.metadata import requires

    extra = [spec for spec in requires("torchrl_csac") if re.search(r"extra\s*==\s*.recipes.", spec)]
    declared = {re.match(r"[A-Za-z0-9_.-]+", spec)[0].lower() for spec in extra}
    # import name -> distribution (omegaconf is hydra-core's own dependency)
    distributions = {"hydra": "hydra-core", "omegaconf": "hydra-core", "pydantic": "pydantic", "tqdm": "tqdm",
                     "gymnasium": "gymnasium"}
    assert set(distributions) == RECIPE_DEPENDENCIES - LIBRARY_DEPENDENCIES - {"csac_recipe"}
    assert set(distributions.values()) <= declared, sorted(declared)


def test_neither_library_nor_recipe_imports_the_study():
    modules = [*PACKAGE.rglob("*.py"), *RECIPE.rglob("*.py"), *(ROOT / "recipes").rglob("*.py")]
    offenders = {str(p.relative_to(ROOT)): sorted(m for m in _imported_modules(p) if m.split(".")[0] == "study")
                 for p in modules}
    assert not {k: v for k, v in offenders.items() if v}


def test_library_modules_never_import_the_recipe():
    library = _library_modules()
    assert library, "no library modules found"
    offenders = {
        str(p.relative_to(PACKAGE)): sorted(m for m in _imported_modules(p) if m.split(".")[0] == "csac_recipe")
        for p in library
    }
    assert not {k: v for k, v in offenders.items() if v}


def test_the_layout_check_sees_a_recipe_import(tmp_path):
    module = tmp_path / "mod.py"
    module.write_text("def f():\n    from csac_recipe.config import validate\n")
    assert "csac_recipe.config" in _imported_modules(module)


def test_the_dependency_check_sees_a_module_level_import_but_not_a_deferred_one(tmp_path):
    module = tmp_path / "mod.py"
    module.write_text("import hydra\nfrom torch import nn\n\ndef f():\n    import gymnasium\n")
    assert _top_level_imports(module) == {"hydra", "torch"}
