"""conefit: automatic fitting of conical envelopes to free-form surfaces for flank CNC machining.

Find the patches of a surface that a conical tool can flank-mill, the tool's motion for each, and how far the
envelope is from the surface (the paper "Automatic fitting of conical envelopes to free-form surfaces for flank
CNC machining"). Lengths are in the model's units unless a call says ``normalized=True``::

    import conefit
    surface = conefit.Surface.open("blade.step", faces=[0])
    tool = conefit.Tool.from_radii(1.0, 3.0, 20.0)        # r1, r2, flute length (model units)
    fit = conefit.fit(surface, tool)                      # the GIL is released while it runs
    print(fit.selected_coverage, [p.max_error for p in fit.patches])
    fit.write("out")                                      # every file `conefit fit -o out` writes

The work is done by the Rust library (the extension module ``conefit._conefit``).
"""

from ._conefit import (
    DEFAULT_TOLERANCE,
    Error,
    Fit,
    Patch,
    ReadError,
    Surface,
    Sweep,
    Tool,
    __version__,
    default_params,
    fit,
    sweep,
)

__all__ = [
    "DEFAULT_TOLERANCE",
    "Error",
    "Fit",
    "Patch",
    "ReadError",
    "Surface",
    "Sweep",
    "Tool",
    "__version__",
    "default_params",
    "fit",
    "sweep",
]
