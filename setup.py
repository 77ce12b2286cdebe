"""The build's one hook: the wheel carries the shipped configs and URDFs.

``configs/`` and ``robots/`` stay at the repository's top (the project's layout); at build
time they are copied, with their relative layout, to ``fdi/shipped/`` in the wheel, so a
config's ``source: ../robots/reyes_kelly.urdf`` resolves there too and an installed fdi runs
``fdi-sim --robot reyes_kelly`` by name (``fdi.config.shipped``). Everything else about
the build is in pyproject.toml.
"""

from __future__ import annotations

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
SHIPPED = ("configs", "robots")  # folders of the repository, shipped whole
SUFFIXES = (".yaml", ".urdf")


def shipped_files(root: Path = ROOT) -> list[tuple[Path, Path]]:
    """(source, path inside the wheel) of every shipped file, in a stable order."""
    return [
        (src, Path("fdi", "shipped", src.relative_to(root)))
        for folder in SHIPPED
        for src in sorted((root / folder).rglob("*"))
        if src.is_file() and src.suffix in SUFFIXES
    ]


class BuildPy(build_py):
    """build_py, then the shipped files into the build's fdi/shipped/."""

    def run(self) -> None:
        super().run()
        for src, inside in shipped_files():
            dest = Path(self.build_lib) / inside
            self.mkpath(str(dest.parent))
            self.copy_file(str(src), str(dest))


if __name__ == "__main__":  # setuptools' build backend runs this file as __main__
    setup(cmdclass={"build_py": BuildPy})
