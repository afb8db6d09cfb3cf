"""Pictures of scenes and trajectories: figures, animations and an interactive 3D viewer.

This subpackage needs the optional extra ``viz`` (``pip install "vofabrik[viz]"``: matplotlib,
tqdm, Pillow, imageio-ffmpeg and viser). The core library never imports it. Modules:

* :mod:`vofabrik.viz.shapes`: what to draw, as plain arrays (no plotting library needed).
* :mod:`vofabrik.viz.figures`: matplotlib figures of a scene and a trajectory, per-step plots.
* :mod:`vofabrik.viz.paper_figures`: the paper's Figure 1 panels, drawn by us.
* :mod:`vofabrik.viz.benchmark_plots`: plots of benchmark and scaling tables.
* :mod:`vofabrik.viz.animate`: GIF / MP4 animation of a trajectory.
* :mod:`vofabrik.viz.viewer`: the browser viewer (viser).
* :mod:`vofabrik.viz.report`: the experiment's figures, written next to its table.

Importing this package itself imports no plotting library.
"""

#: Modules of the ``viz`` extra; an ImportError naming one of them means the extra is missing.
OPTIONAL_MODULES = frozenset(
    {"matplotlib", "mpl_toolkits", "tqdm", "PIL", "imageio_ffmpeg", "viser", "websockets"}
)

INSTALL_HINT = 'pip install "vofabrik[viz]"'


def missing_extra(exc: ImportError) -> bool:
    """True when ``exc`` says a module of the ``viz`` extra is not installed."""
    name = (exc.name or "").split(".")[0]
    return isinstance(exc, ModuleNotFoundError) and name in OPTIONAL_MODULES
