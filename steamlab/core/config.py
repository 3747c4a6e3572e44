"""Structured-config schemas (Hydra ConfigStore) and the checks run before any work starts.

The top-level schema ``config_schema`` types ``grid``, ``run``, ``output`` and
``seed``; the scene schema ``schema/scene/scene`` types every physical parameter;
each plugin's parameter dataclass is its group's schema (see registry.py).  Hydra
then rejects a misspelt key or a wrong type with the key named, and ``validate``
rejects values out of range with the key, the value and what is allowed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, List, Optional

from omegaconf import MISSING

from steamlab.physics.saturation import LAWS
from steamlab.physics.units import register_resolvers

register_resolvers()  # ${steamlab.stokes_rate:...} and the others, for scenes in SI units


@dataclass
class GridConfig:
    shape: List[int] = field(default_factory=lambda: [32, 32, 32])  # [nx, ny, nz]
    h: float = 1.0  # cell size (grid units: the thesis is dimensionless)
    sides: str = "wall"  # wall | periodic | open (steamlab.core.grid)
    top: str = "open"  # open | wall


PRECISIONS = ("float64", "float32")
FIELDS_PRECISIONS = ("run", "float32")  # output.fields_precision (docs/outputs.md#fields)


@dataclass
class RunConfig:
    steps: int = 600
    dt: float = 0.1
    progress: bool = True  # a progress bar on the terminal
    # a single run's first compile: a second process compiles kernels too (docs/performance.md#start-up)
    compile_helper: bool = True
    numba_threads: int = 0  # 0: numba's default (all cores)
    check_every: int = 1  # NaN/Inf guard schedule, in steps
    max_cfl: float = 50.0  # blow-up guard: stop when the face CFL exceeds it (0: off)
    precision: str = "float64"  # float64 | float32: the type of the fields and droplets (solvers work in float64)
    resume: Optional[str] = None  # a checkpoint file, or a run directory (its latest checkpoint), to continue from
    # the memory a run may hold, GiB (0: what the machine or its cgroup has available; docs/performance.md#memory)
    memory_gb: float = 0.0


@dataclass
class OutputConfig:
    fields_every: int = 50  # steps between snapshots in fields.nc (0: only the last step)
    frames_every: int = 10  # steps between rendered frames (render=none writes none)
    dir: Optional[str] = None  # default: Hydra's output directory
    checkpoint_every: int = 0  # steps between checkpoints in checkpoints/ (0: none)
    # fields.nc's type: run (run.precision, so the saved water budget closes to round-off) | float32
    fields_precision: str = "run"


@dataclass
class TermsConfig:
    """Physics switches (docs/model.md#terms: model only what a scene needs; what is off costs nothing)."""

    buoyancy: bool = True
    confinement: bool = True
    external_force: bool = True
    latent_heat: bool = True
    diffuse_temperature: bool = True
    diffuse_vapor: bool = True
    viscosity: bool = True  # acts only where scene.nu > 0
    particles: bool = True
    emitter: bool = True  # the water surface: the bottom layer reset to T_bottom, qv_bottom each step


WALL_CONDITIONS = ("no_slip", "free_slip")  # scene.walls (steamlab/diffusion/bc.py)


@dataclass
class WallsConfig:
    """The viscous condition of each wall (docs/model.md#boundaries): no_slip (the default) or free_slip
    (zero normal velocity, no shear stress).  It acts through the viscosity, so only where scene.nu > 0."""

    sides: str = "no_slip"  # the side walls (grid.sides=wall)
    bottom: str = "no_slip"  # the floor (always a wall)
    top: str = "no_slip"  # the lid (grid.top=wall)


@dataclass
class PlateConfig:
    """Values a plate holds on its face (null: none held) by a Dirichlet condition of the diffusion plugin."""

    T: Optional[float] = None  # temperature, through the heat diffusion (scene.D_t)
    qv: Optional[float] = None  # vapour density, through the vapour diffusion (scene.D_0 T)


@dataclass
class PlatesConfig:
    """Fixed-temperature / fixed-vapour plates (docs/model.md#boundaries): the bottom one replaces the
    water surface (scene.terms.emitter=false), the top one needs grid.top=wall."""

    bottom: PlateConfig = field(default_factory=PlateConfig)
    top: PlateConfig = field(default_factory=PlateConfig)


@dataclass
class ShapeConfig:
    """A solid (``scene.solids``) or the water's footprint (``scene.water``), in fractions of the
    domain extent (steamlab/physics/solids.py): a box, or a cylinder (a tube when inner > 0)."""

    shape: str = MISSING  # box | cylinder (scene.water also: floor, the whole floor, its default)
    lo: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # box: lower corner (x, y, z)
    hi: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # box: upper corner
    centre: List[float] = field(default_factory=lambda: [0.5, 0.5])  # cylinder: the axis (x, y)
    radius: float = 0.0  # cylinder: outer radius, a fraction of the x extent
    inner: float = 0.0  # cylinder: inner radius (> 0: a tube, such as a cup's wall)
    z: List[float] = field(default_factory=lambda: [0.0, 1.0])  # cylinder: bottom and top


@dataclass
class BreezeConfig:
    """A wind blowing through the box, held at its far-field value in sponges at the upwind and
    downwind sides (steamlab/physics/forces.py Breeze)."""

    velocity: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # the wind (h / time); 0: calm
    relax: float = 1.0  # time over which the sponge pulls the air to the wind
    width: float = 0.15  # each sponge's width, a fraction of the extent


@dataclass
class FieldShapeConfig:
    """An initial field (``scene.initial.T``, ``.qv``, ``.velocity``; steamlab/physics/initial.py): a named
    analytic shape over the room's value (T_a, qv_ambient; the velocity over rest), or a NetCDF field."""

    shape: str = "none"  # none | blob | zalesak (scalars) | taylor_green | rotation | uniform (velocity) | netcdf
    centre: List[float] = field(default_factory=lambda: [0.5, 0.5, 0.5])  # (x, y, z), fractions of the extent
    radius: float = 0.1  # blob (tophat radius, gaussian std; x extent), zalesak disk, rotation core (the plane's min)
    amplitude: float = 0.0  # blob, zalesak: the value over the background; taylor_green: the peak speed (h / time)
    profile: str = "gaussian"  # blob: gaussian | tophat
    plane: str = "xz"  # zalesak, taylor_green, rotation: the 2-D pattern's plane (xz | xy | yz), extruded across it
    modes: List[int] = field(default_factory=lambda: [1, 1])  # taylor_green: half-wavelengths across the box
    slot: List[float] = field(default_factory=lambda: [0.05, 0.25])  # zalesak: slot width, length (as radius)
    omega: float = 0.0  # rotation: angular speed (rad / time), counter-clockwise in the plane
    velocity: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # uniform: [U, V, W] (h / time)
    path: Optional[str] = None  # netcdf: the file (e.g. a run's fields.nc)
    variable: Optional[str] = None  # netcdf: the scalar's variable (temperature, vapor); the velocity reads u, v, w
    time_index: int = -1  # netcdf: the record along time, if the variable has one (-1: the last)


@dataclass
class InitialConfig:
    """The state at t = 0 (docs/scenes.md#validation); every shape ``none``: the room at rest."""

    T: FieldShapeConfig = field(default_factory=FieldShapeConfig)
    qv: FieldShapeConfig = field(default_factory=FieldShapeConfig)
    velocity: FieldShapeConfig = field(default_factory=FieldShapeConfig)


@dataclass
class DropletConfig:
    """Droplets at t = 0 (``scene.droplets``): a block of count droplets spread evenly over size about
    position (fractions of the extent); the default count [1, 1, 1] is one droplet at position."""

    position: List[float] = field(default_factory=lambda: [0.5, 0.5, 0.5])
    velocity: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # h / time
    mass: float = 0.01  # each droplet's water mass (density x h^3)
    count: List[int] = field(default_factory=lambda: [1, 1, 1])
    size: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class SceneConfig:
    name: str = MISSING
    description: str = ""
    units: str = "grid"  # grid (the thesis's dimensionless units) | SI (m, s, K, kg/m^3: scene=physical)
    saturation: str = "thesis"  # thesis: S_a exp(-S_b / (T + S_s)) | buck: water's, T in K (physics/saturation.py)
    # Table 3.1
    rho: float = 1.0
    rho_reading: str = "forces"  # forces: rho divides the body forces | projection: the thesis's (A.4)-(A.5)
    k_b: float = 1.5
    T_a: float = 1.0
    C_D: float = 0.07
    beta: float = 1.3
    T_bottom: float = 2.0
    T_bottom_noise: float = 0.0
    qv_bottom: float = 0.5
    qv_bottom_noise: float = 1.0
    # values the thesis leaves open (each scene file says where its values come from)
    qv_ambient: float = 0.0
    alpha: float = 1.0
    S_a: float = 1.0
    S_b: float = 1.0
    S_s: float = 0.0
    Q: float = 0.0
    D_0: float = 0.0
    D_t: float = 0.0
    epsilon: float = 0.0
    nu: float = 0.0  # kinematic viscosity (h^2/time); 0: inviscid, as in the thesis (docs/model.md#viscosity)
    walls: WallsConfig = field(default_factory=WallsConfig)  # no_slip | free_slip per wall (with nu > 0)
    plates: PlatesConfig = field(default_factory=PlatesConfig)  # Dirichlet T / qv on the bottom and top faces
    particle_mass: float = 0.01
    max_particles: int = 500_000
    gravity: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # the steam's extinction cross-section per unit mass (sigma_t = extinction x steam density), which
    # the renderer uses unless render.extinction is set: 4 per unit density per cell in grid units
    extinction: float = 4.0
    wind: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # solid obstacles (cells whose centre is inside a shape) and the water surface's footprint (null: the floor)
    breeze: BreezeConfig = field(default_factory=BreezeConfig)
    solids: List[ShapeConfig] = field(default_factory=list)
    water: ShapeConfig = field(default_factory=lambda: ShapeConfig(shape="floor"))  # floor: all of it
    terms: TermsConfig = field(default_factory=TermsConfig)
    # validation scenes (docs/scenes.md#validation): the state at t = 0, droplets, a prescribed velocity
    initial: InitialConfig = field(default_factory=InitialConfig)
    droplets: List[DropletConfig] = field(default_factory=list)
    kinematic: bool = False  # true: the velocity is scene.initial.velocity, held (no forces, advection, projection)


CASE_OUTCOMES = ("bounded", "refused")


@dataclass
class CaseConfig:
    """A hard case of the stability study (conf/case/NAME.yaml, ``+case=NAME``): what it tests
    and the outcome it must have, which steamlab-collect checks."""

    name: Optional[str] = None
    description: str = ""
    expect: Optional[str] = None  # bounded | refused
    budget_tol: Optional[float] = 1e-8  # largest |water_budget_error| a bounded case may have (null: not checked)


@dataclass
class Config:
    scene: Any = MISSING
    advection: Any = MISSING
    diffusion: Any = MISSING
    pressure: Any = MISSING
    noise: Any = MISSING
    drag: Any = MISSING
    render: Any = MISSING
    grid: GridConfig = field(default_factory=GridConfig)
    run: RunConfig = field(default_factory=RunConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    seed: int = 0
    study: Optional[str] = None  # set by a study's experiment file; steamlab-collect writes its report
    case: CaseConfig = field(default_factory=CaseConfig)  # set by conf/case/NAME.yaml
    objective: Any = None  # +objective=NAME: the run's loss against a target (steamlab/objective)


def store() -> None:
    """Register every schema in Hydra's ConfigStore (idempotent)."""
    from hydra.core.config_store import ConfigStore

    from steamlab.core.registry import store_schemas

    cs = ConfigStore.instance()
    cs.store(name="config_schema", node=Config)
    cs.store(group="schema/scene", name="scene", node=SceneConfig)
    store_schemas()
    try:  # hydra/sweeper=optuna: Hydra's plugin scan misses it in editable installs
        from hydra_plugins.steamlab_optuna_sweeper import register as register_sweeper
    except ImportError:
        pass
    else:
        register_sweeper()
    try:  # the studies' search path: Hydra's plugin scan misses it in editable installs
        from hydra_plugins.steamlab_searchpath.steamlab_searchpath import register
    except ImportError:
        return
    register()


UNITS = ("grid", "SI")
RHO_READINGS = ("forces", "projection")


class ConfigError(ValueError):
    """A configuration value that is out of range; the message names key, value and what is allowed."""


def _need(ok: bool, key: str, value, allowed: str) -> None:
    if not ok:
        raise ConfigError(f"{key}={value!r} is not allowed: {allowed}")


def _known_keys(section, schema, key: str) -> None:
    """``+key=value`` bypasses the schema; catch keys the schema does not know."""
    import dataclasses

    allowed = {f.name for f in dataclasses.fields(schema)}
    unknown = sorted(set(section.keys()) - allowed)
    if unknown:
        raise ConfigError(f"{key} has no key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}")


def validate(cfg) -> None:
    """Range checks on the composed config, before any work starts."""
    g, r, o, s = cfg.grid, cfg.run, cfg.output, cfg.scene
    if "experiment" in cfg:
        raise ConfigError(
            f"experiment={cfg.experiment!r} was not loaded as a study from experiments/ "
            "(its search path is missing); a study must change the run, not add a key"
        )
    for section, schema, key in (
        (g, GridConfig, "grid"),
        (r, RunConfig, "run"),
        (o, OutputConfig, "output"),
        (s, SceneConfig, "scene"),
        (s.terms, TermsConfig, "scene.terms"),
        (s.breeze, BreezeConfig, "scene.breeze"),
    ):
        _known_keys(section, schema, key)
    _validate_initial(s)
    _need(len(g.shape) == 3, "grid.shape", list(g.shape), "give three cell counts [nx, ny, nz]")
    for ax, n in zip("xyz", g.shape):
        _need(n >= 1, "grid.shape", list(g.shape), f"n{ax} must be >= 1")
    _need(g.shape[2] >= 2, "grid.shape", list(g.shape), "nz must be >= 2 (the surface layer and air above)")
    _need(g.h > 0 and math.isfinite(g.h), "grid.h", g.h, "a positive finite cell size")
    _need(r.steps >= 0, "run.steps", r.steps, "an integer >= 0")
    _need(r.dt >= 0 and math.isfinite(r.dt), "run.dt", r.dt, "a finite time step >= 0")
    _need(r.numba_threads >= 0, "run.numba_threads", r.numba_threads, "0 (all cores) or a thread count >= 1")
    _need(
        r.memory_gb >= 0 and math.isfinite(r.memory_gb),
        "run.memory_gb",
        r.memory_gb,
        "0 (the memory available) or a budget in GiB > 0",
    )
    _need(r.check_every >= 1, "run.check_every", r.check_every, "an integer >= 1")
    _need(
        r.max_cfl >= 0 and math.isfinite(r.max_cfl),
        "run.max_cfl",
        r.max_cfl,
        "a CFL number >= 0 beyond which the run counts as blown up (0: off)",
    )
    _need(r.precision in PRECISIONS, "run.precision", r.precision, "one of " + ", ".join(PRECISIONS))
    _need(o.fields_every >= 0, "output.fields_every", o.fields_every, "an integer >= 0 (0: only the last step)")
    _need(o.frames_every >= 0, "output.frames_every", o.frames_every, "an integer >= 0")
    _need(o.checkpoint_every >= 0, "output.checkpoint_every", o.checkpoint_every, "an integer >= 0 (0: no checkpoints)")
    _need(
        o.fields_precision in FIELDS_PRECISIONS,
        "output.fields_precision",
        o.fields_precision,
        "one of " + ", ".join(FIELDS_PRECISIONS) + " (run: fields.nc in run.precision)",
    )
    c = cfg.get("case")
    if c is not None and c.get("expect") is not None:
        _need(c.expect in CASE_OUTCOMES, "case.expect", c.expect, "one of " + ", ".join(CASE_OUTCOMES))
    if c is not None and c.get("budget_tol") is not None:
        _need(c.budget_tol > 0, "case.budget_tol", c.budget_tol, "a relative error > 0, or null (not checked)")
    _need(s.rho > 0, "scene.rho", s.rho, "a density coefficient > 0")
    _need(
        s.rho_reading in RHO_READINGS,
        "scene.rho_reading",
        s.rho_reading,
        "forces (rho divides the body forces) or projection (the thesis's inconsistent projection, "
        "docs/model.md#density)",
    )
    _need(s.T_a > 0, "scene.T_a", s.T_a, "an ambient temperature > 0 (buoyancy divides by it)")
    _need(s.C_D >= 0, "scene.C_D", s.C_D, "a drag coefficient >= 0")
    _need(s.beta > 0, "scene.beta", s.beta, "a drag exponent > 0")
    for key in ("alpha", "S_a", "S_b", "D_0", "D_t", "epsilon", "qv_ambient", "qv_bottom"):
        _need(getattr(s, key) >= 0, f"scene.{key}", getattr(s, key), "a value >= 0")
    _need(
        s.qv_bottom + min(s.qv_bottom_noise, 0.0) >= 0,
        "scene.qv_bottom_noise",
        s.qv_bottom_noise,
        "qv_bottom + qv_bottom_noise * n must stay >= 0 for n in [0, 1]",
    )
    _need(s.nu >= 0 and math.isfinite(s.nu), "scene.nu", s.nu, "a finite kinematic viscosity >= 0 (0: off)")
    _walls_and_plates(cfg)
    _need(s.particle_mass > 0, "scene.particle_mass", s.particle_mass, "a droplet mass > 0")
    _need(
        s.extinction >= 0 and math.isfinite(s.extinction),
        "scene.extinction",
        s.extinction,
        "a finite extinction cross-section per unit mass >= 0",
    )
    _need(s.max_particles >= 0, "scene.max_particles", s.max_particles, "an integer >= 0")
    _need(len(s.gravity) == 3, "scene.gravity", list(s.gravity), "a 3-vector [gx, gy, gz]")
    _need(len(s.wind) == 3, "scene.wind", list(s.wind), "a 3-vector [fx, fy, fz]")
    b = s.breeze
    _need(
        len(b.velocity) == 3 and all(math.isfinite(c) for c in b.velocity),
        "scene.breeze.velocity",
        list(b.velocity),
        "a finite 3-vector [Ux, Uy, Uz]",
    )
    _need(b.relax > 0 and math.isfinite(b.relax), "scene.breeze.relax", b.relax, "a relaxation time > 0")
    _need(
        0 < b.width <= 0.5, "scene.breeze.width", b.width, "a fraction of the extent in (0, 0.5] (a sponge at each end)"
    )
    if any(c != 0 for c in b.velocity[:2]):
        _need(
            g.sides != "wall",
            "scene.breeze.velocity",
            list(b.velocity),
            "a horizontal wind needs grid.sides=open (or periodic) to blow through; the side walls would stop it",
        )
    Tmin = min(s.T_a, s.T_bottom, s.T_bottom + s.T_bottom_noise)
    _need(s.units in UNITS, "scene.units", s.units, "one of " + ", ".join(UNITS))
    _need(s.saturation in LAWS, "scene.saturation", s.saturation, "one of " + ", ".join(LAWS))
    if s.saturation == "buck":
        Tmax = max(s.T_a, s.T_bottom, s.T_bottom + s.T_bottom_noise)
        _need(
            200.0 <= Tmin and Tmax <= 400.0,
            "scene.T_a",
            s.T_a,
            f"scene.saturation=buck takes temperatures in kelvin (200 to 400 K), but T_a, T_bottom and "
            f"T_bottom + T_bottom_noise span {Tmin:g} to {Tmax:g}",
        )
    else:
        _need(Tmin + s.S_s > 0, "scene.S_s", s.S_s, "T + S_s must stay > 0 for the saturation formula (2.9)")


SCALAR_SHAPES = ("none", "blob", "zalesak", "netcdf")
VELOCITY_SHAPES = ("none", "taylor_green", "rotation", "uniform", "netcdf")
PLANES = ("xz", "xy", "yz")


def _validate_initial(s) -> None:
    """scene.initial, scene.droplets and scene.kinematic (the checks that need no grid; the grid's are in
    steamlab/physics/initial.py, also before any work)."""
    init, drops = s.get("initial"), s.get("droplets")
    if init is not None:
        _known_keys(init, InitialConfig, "scene.initial")
        for name, shapes in (("T", SCALAR_SHAPES), ("qv", SCALAR_SHAPES), ("velocity", VELOCITY_SHAPES)):
            f, key = init[name], f"scene.initial.{name}"
            _known_keys(f, FieldShapeConfig, key)
            _need(f.shape in shapes, f"{key}.shape", f.shape, "one of " + ", ".join(shapes))
            if f.shape == "none":
                continue
            _need(
                len(f.centre) == 3 and all(0.0 <= c <= 1.0 for c in f.centre),
                f"{key}.centre",
                list(f.centre),
                "[x, y, z], fractions of the extent in [0, 1]",
            )
            _need(f.radius > 0 and math.isfinite(f.radius), f"{key}.radius", f.radius, "a fraction of the extent > 0")
            _need(math.isfinite(f.amplitude), f"{key}.amplitude", f.amplitude, "a finite value")
            _need(f.profile in ("gaussian", "tophat"), f"{key}.profile", f.profile, "gaussian or tophat")
            _need(f.plane in PLANES, f"{key}.plane", f.plane, "one of " + ", ".join(PLANES))
            modes_ok = len(f.modes) == 2 and all(m >= 1 for m in f.modes)
            _need(modes_ok, f"{key}.modes", list(f.modes), "two integers >= 1")
            _need(
                f.shape != "zalesak" or len(f.slot) == 2 and all(0 < c < 2 * f.radius for c in f.slot),
                f"{key}.slot",
                list(f.slot),
                "[width, length], each > 0 and below the disk's diameter 2 x radius",
            )
            _need(math.isfinite(f.omega), f"{key}.omega", f.omega, "a finite angular speed (rad / time)")
            _need(
                len(f.velocity) == 3 and all(math.isfinite(c) for c in f.velocity),
                f"{key}.velocity",
                list(f.velocity),
                "a finite 3-vector [U, V, W]",
            )
            if f.shape == "netcdf":
                _need(bool(f.path), f"{key}.path", f.path, "the NetCDF file to read (e.g. a run's fields.nc)")
                if name != "velocity":
                    _need(bool(f.variable), f"{key}.variable", f.variable, "the variable to read (e.g. temperature)")
        if s.get("kinematic"):
            _need(
                init.velocity.shape != "none",
                "scene.kinematic",
                True,
                "a prescribed velocity: set scene.initial.velocity.shape (taylor_green, rotation, uniform or netcdf)",
            )
    elif s.get("kinematic"):
        _need(False, "scene.kinematic", True, "a prescribed velocity: set scene.initial.velocity")
    for n, d in enumerate(drops or []):
        key = f"scene.droplets[{n}]"
        _known_keys(d, DropletConfig, key)
        _need(bool(s.terms.particles), key, dict(d), "droplets need scene.terms.particles=true")
        _need(d.mass > 0 and math.isfinite(d.mass), f"{key}.mass", d.mass, "a droplet mass > 0")
        for k in ("position", "velocity", "size"):
            v = list(d[k])
            _need(len(v) == 3 and all(math.isfinite(c) for c in v), f"{key}.{k}", v, "a finite 3-vector")
        _need(len(d.count) == 3 and all(c >= 1 for c in d.count), f"{key}.count", list(d.count), "three counts >= 1")
        _need(all(0 <= c <= 1 for c in d.size), f"{key}.size", list(d.size), "fractions of the extent in [0, 1]")


def _walls_and_plates(cfg) -> None:
    """scene.walls and scene.plates against the grid, the terms and the diffusion plugin."""
    g, s = cfg.grid, cfg.scene
    walls, plates = s.get("walls"), s.get("plates")
    if walls is not None:
        _known_keys(walls, WallsConfig, "scene.walls")
        for key in ("sides", "bottom", "top"):
            c = walls[key]
            _need(c in WALL_CONDITIONS, f"scene.walls.{key}", c, "one of " + ", ".join(WALL_CONDITIONS))
        _need(
            walls.sides == "no_slip" or g.sides == "wall",
            "scene.walls.sides",
            walls.sides,
            f"free_slip needs side walls (grid.sides=wall), but grid.sides={g.sides} has none",
        )
        _need(
            walls.top == "no_slip" or g.top == "wall",
            "scene.walls.top",
            walls.top,
            "free_slip needs a lid (grid.top=wall), but grid.top=open has none",
        )
    if plates is None:
        return
    _known_keys(plates, PlatesConfig, "scene.plates")
    held = []
    for face in ("bottom", "top"):
        _known_keys(plates[face], PlateConfig, f"scene.plates.{face}")
        for q in ("T", "qv"):
            v = plates[face][q]
            if v is None:
                continue
            key = f"scene.plates.{face}.{q}"
            held.append((key, v))
            _need(math.isfinite(v), key, v, "a finite value, or null (no plate)")
            if q == "qv":
                _need(v >= 0, key, v, "a vapour density >= 0")
                _need(
                    s.D_0 > 0 and s.terms.diffuse_vapor,
                    key,
                    v,
                    "a vapour plate acts through the vapour diffusion: it needs scene.D_0 > 0 and "
                    "scene.terms.diffuse_vapor=true",
                )
            else:
                _need(
                    s.D_t > 0 and s.terms.diffuse_temperature,
                    key,
                    v,
                    "a temperature plate acts through the heat diffusion: it needs scene.D_t > 0 and "
                    "scene.terms.diffuse_temperature=true",
                )
                if s.saturation == "thesis":
                    _need(v + s.S_s > 0, key, v, "T + S_s must stay > 0 for the saturation formula (2.9)")
            if face == "top":
                _need(
                    g.top == "wall",
                    key,
                    v,
                    "a top plate needs a lid: set grid.top=wall (an open top lets the air out and holds no value)",
                )
            else:
                _need(
                    not s.terms.emitter,
                    key,
                    v,
                    "a bottom plate replaces the water surface: set scene.terms.emitter=false",
                )
    if held:
        key, v = held[0]
        _need(
            cfg.diffusion.name != "none",
            key,
            v,
            "a plate is held by the diffusion plugin, and diffusion=none diffuses nothing; use diffusion=explicit "
            "or implicit",
        )
        _need(
            not s.solids,
            key,
            v,
            "plates with scene.solids are not supported (the masked diffusion has zero-flux walls only)",
        )
