"""The library (``torchrl_csac``) and the recipe's application (``torchrl_csac.recipe``) stay apart:
the recipe uses the library, never the reverse."""
import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "torchrl_csac"


def _imported_modules(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def test_library_modules_never_import_the_recipe():
    library = [p for p in PACKAGE.rglob("*.py") if "recipe" not in p.relative_to(PACKAGE).parts]
    assert library, "no library modules found"
    offenders = {
        str(p.relative_to(PACKAGE)): sorted(m for m in _imported_modules(p) if m.startswith("torchrl_csac.recipe"))
        for p in library
    }
    assert not {k: v for k, v in offenders.items() if v}


def test_the_layout_check_sees_a_recipe_import(tmp_path):
    module = tmp_path / "mod.py"
    module.write_text("def f():\n    from torchrl_csac.recipe.config import validate\n")
    assert "torchrl_csac.recipe.config" in _imported_modules(module)
