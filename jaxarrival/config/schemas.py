"""The schemas of the config groups every run has (the kinds' own live beside each kind).

Hydra composes the YAML files of ``conf/``; the loader (:mod:`jaxarrival.config.compose`) merges
the result into these dataclasses (OmegaConf structured configs), with the schema of the chosen
kind (:mod:`jaxarrival.registry`) in place of each kind group's base schema, so that an unknown
key, a wrong type or a missing value fails at start-up with one line naming the key.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Dict, List, Optional

from omegaconf import MISSING

from jaxarrival.registry import register_group

AIRCRAFT_GROUP = register_group("aircraft", key="kind", default="table", packages=("jaxarrival.model",))
"""The aircraft kinds: each a module of jaxarrival.model with a schema extending AircraftBaseCfg,
registered as ``register_kind("aircraft", NAME, SCHEMA, check=...)``."""

OPERATION_GROUP = register_group("operation", key="kind", default="arrival",
                                 packages=("jaxarrival.operations",))
"""The operations (arrival, departure): each a module of jaxarrival.operations with a schema
extending OperationBaseCfg, registered as ``register_kind("operation", NAME, SCHEMA, check=...,
build=build)``, where ``build(cfg) -> jaxarrival.model.Model``."""

OPTIMIZER_GROUP = register_group("optimizer", key="strategy", default="ga",
                                 packages=("jaxarrival.search",))
"""The strategies: each a module of jaxarrival.search with a schema extending OptimizerCfg,
registered as ``register_kind("optimizer", NAME, SCHEMA, check=..., build=from_config)``, where
``from_config(opt, n_free, tol) -> Strategy``."""


@dataclass
class FlapConfigurationCfg:
    name: str = MISSING
    v_max_kt: float = MISSING
    v_min_kt: float = MISSING
    cl_slope_per_deg: float = MISSING
    cl_offset: float = MISSING
    alpha_min_deg: float = MISSING
    alpha_max_deg: float = MISSING
    cd: List[float] = MISSING


@dataclass
class AircraftBaseCfg:
    """What every aircraft kind shares (``aircraft.kind`` picks the schema)."""

    kind: str = "table"
    name: Optional[str] = None
    npd_thrust: str = "plain"          # plain: NPD entered with F_n; corrected: with F_n/delta (Doc 29)
    openap_type: Optional[str] = None  # openap type of the fuel model (null: no fuel model / the ANP map)
    openap_engine: Optional[str] = None
    brings_approach_speed: ClassVar[bool] = False  # scenario.final.v_kt may be null: the kind's own
    has_lift_curve: ClassVar[bool] = True  # False: the model's alpha is C_L (no lift curve, ANP)


@dataclass
class OperationBaseCfg:
    """What every operation shares (``operation.kind`` picks the schema: conf/operation)."""

    kind: str = "arrival"
    descends: ClassVar[bool] = True  # False: a climb (constraints.gamma_* bound a climb's angles)


@dataclass
class PolishCfg:
    enabled: bool = True
    steps: int = 200
    learning_rate: float = 0.003
    penalty: float = 1000.0


@dataclass
class OptimizerCfg:
    """What every strategy shares: sizes, the stop rule, seeds, checkpoints, the polish."""

    strategy: str = MISSING          # a registered strategy (ga, cmaes, de, ...)
    population_size: int = MISSING   # candidates per restart and generation
    restarts: int = MISSING          # independent searches side by side
    generations: Optional[int] = None        # stop after this many generations (None: no limit)
    max_evaluations: Optional[int] = None    # stop after this many evaluations (whole chunks)
    max_seconds: Optional[float] = None      # stop after this much search time (not reproducible)
    stall_generations: Optional[int] = None  # stop when the best gained < stall_tolerance ...
    stall_tolerance: float = 1e-4            # ... (relative) over this many generations
    seed: int = 0
    checkpoint_every: int = 25
    seed_straight_line: bool = True
    eval_chunk: int = 2
    observer_tile: int = 2048
    polish: PolishCfg = field(default_factory=PolishCfg)


@dataclass
class RunwayCfg:
    """scenario.runway: the threshold itself, or a runway end from an OurAirports runways.csv."""

    latitude_deg: Optional[float] = None     # the threshold, WGS 84 degrees
    longitude_deg: Optional[float] = None
    elevation_ft: Optional[float] = None     # the threshold's elevation above mean sea level
    heading_true_deg: Optional[float] = None  # landing course, degrees clockwise from true north
    runways_csv: Optional[str] = None        # or: an OurAirports-format runways.csv ...
    airport: Optional[str] = None            # ... its airport_ident (e.g. EGLL) ...
    ident: Optional[str] = None              # ... and the runway end landed on (e.g. 27L)
    name: Optional[str] = None               # a label for maps (default: 'AIRPORT IDENT' or 'runway')


@dataclass
class EndPointCfg:
    # a runway-frame scenario (no scenario.runway): the point itself
    x_m: Optional[float] = None
    y_m: Optional[float] = None
    h_ft: Optional[float] = None             # above the threshold
    v_kt: Optional[float] = MISSING          # indicated airspeed (both kinds of scenario); final:
                                             # null takes the aircraft's approach speed (ANP)
    # a runway scenario, initial point: a direction and distance from the threshold, or a fix;
    # its height h_ft above the threshold or altitude_ft above mean sea level
    angle_off_centreline_deg: Optional[float] = None  # clockwise from the extended centreline
    bearing_deg: Optional[float] = None      # or the true bearing from the threshold to the point
    distance_nm: Optional[float] = None      # geodesic distance from the threshold
    latitude_deg: Optional[float] = None     # or the point itself, WGS 84 degrees
    longitude_deg: Optional[float] = None
    altitude_ft: Optional[float] = None      # above mean sea level
    # a runway scenario, final point: the glide-slope intercept
    glide_path_deg: Optional[float] = None
    threshold_crossing_height_ft: Optional[float] = None
    intercept_height_ft: Optional[float] = None  # above the threshold


@dataclass
class ScenarioCfg:
    initial: EndPointCfg = field(default_factory=EndPointCfg)
    final: EndPointCfg = field(default_factory=EndPointCfg)
    runway: Optional[RunwayCfg] = None       # set: a runway scenario (conf/scenario/runway.yaml)


@dataclass
class AtmosphereCfg:
    k_coeff: float = MISSING
    t0: float = MISSING
    lapse_per_m: float = MISSING
    exponent: float = MISSING
    rho0_kg_m3: float = MISSING
    g_m_s2: float = MISSING
    pressure_lapse_per_ft: float = 6.8756e-6    # ISA delta = (1 - a h_ft)^b (Doc 29 vol. 2 app. B)
    pressure_exponent: float = 5.2559
    temperature_sl_c: float = 15.0
    temperature_lapse_c_per_ft: float = 0.0019812


@dataclass
class EstablishedCfg:
    """constraints.established: established on the final approach course at the end point."""

    enabled: Optional[bool] = None           # None: on for a runway scenario, off otherwise
    heading_tolerance_deg: float = MISSING   # |heading - runway course| at the end point
    gamma_min_deg: float = MISSING           # flight-path angle bounds at the end point
    gamma_max_deg: float = MISSING


@dataclass
class BankLimitCfg:
    """One height band of a departure's bank limit (PANS-OPS)."""

    below_ft: float = MISSING   # up to this height above the field ...
    max_deg: float = MISSING    # ... the bank stays within this


@dataclass
class DepartureConstraintsCfg:
    """constraints.departure (conf/constraints/departure.yaml): PANS-OPS limits of a departure."""

    bank_limits: List[BankLimitCfg] = MISSING  # increasing heights; above the last: bank_max_deg
    straight_below_ft: float = MISSING         # the earliest turn height above the field
    straight_tolerance_deg: float = MISSING    # below it the track within this of the runway's


@dataclass
class ConstraintsCfg:
    bank_max_deg: float = MISSING
    gamma_min_deg: float = MISSING
    gamma_max_deg: float = MISSING
    flight_time_max_s: Optional[float] = None
    feasibility_tolerance: float = 1e-9
    established: EstablishedCfg = field(default_factory=EstablishedCfg)
    departure: Optional[DepartureConstraintsCfg] = None  # a departure's (operation=departure)


@dataclass
class BoxCfg:
    x_min_m: float = MISSING
    x_max_m: float = MISSING
    y_min_m: float = MISSING
    y_max_m: float = MISSING
    h_min_m: float = MISSING
    h_max_m: float = MISSING


@dataclass
class ParameterizationCfg:
    order: int = MISSING
    nodes: int = MISSING
    box: BoxCfg = field(default_factory=BoxCfg)


@dataclass
class NPDCfg:
    thrusts_lbf: List[float] = MISSING
    distances_ft: List[float] = MISSING
    sel_db: List[List[float]] = MISSING
    lamax_db: List[List[float]] = MISSING


@dataclass
class LateralCfg:
    gamma_a: float = MISSING
    gamma_k_per_m: float = MISSING
    gamma_l_max_m: float = MISSING
    lambda_a: float = MISSING
    lambda_b_per_deg: float = MISSING
    lambda_c: float = MISSING
    lambda_k_per_deg: float = MISSING
    lambda_beta_max_deg: float = MISSING


@dataclass
class InstallationCfg:
    a: float = MISSING
    exponent: float = MISSING
    b: float = MISSING


@dataclass
class NoiseCfg:
    model: str = MISSING
    scaled_distance: str = MISSING
    reference_speed_kt: float = MISSING
    min_distance_m: float = MISSING
    noise_fraction_floor: float = MISSING
    indoor_reduction_db: float = MISSING
    npd: NPDCfg = field(default_factory=NPDCfg)
    lateral: LateralCfg = field(default_factory=LateralCfg)
    installation: InstallationCfg = field(default_factory=InstallationCfg)


@dataclass
class DoseResponseCfg:
    kind: str = MISSING
    coeff: Optional[float] = None
    threshold_db: Optional[float] = None
    exponent: Optional[float] = None
    cap_percent: Optional[float] = None
    intercept: Optional[float] = None
    slope_per_db: Optional[float] = None


@dataclass
class PopulationCfg:
    kind: str = MISSING
    name: Optional[str] = None
    path: Optional[str] = None
    x_min_m: Optional[float] = None
    y_max_m: Optional[float] = None
    cell_dx_m: Optional[float] = None
    cell_dy_m: Optional[float] = None
    symbols: Optional[Dict[str, float]] = None
    threshold_x_m: Optional[float] = None  # raster only: the threshold's easting, metres
    threshold_y_m: Optional[float] = None  # raster only: the threshold's northing, metres
    runway_heading_deg: Optional[float] = None  # raster only: landing direction from grid north
    crs: Optional[str] = None  # raster in a runway scenario: its coordinate system if the file lacks one
    margin_m: float = 5000.0
    clip_box: bool = False     # shrink the search box to lie inside the data, margin_m to spare


@dataclass
class HSDCfg:
    """night.hsd: %HSD = a + b L_night + c L_night^2 where L_night >= lower_db (else 0)."""

    a: float = MISSING
    b: float = MISSING
    c: float = MISSING
    lower_db: float = MISSING


@dataclass
class NightCfg:
    """conf/night: the night period and its metrics, for a traffic run (docs/traffic.md)."""

    period_h: float = MISSING         # T of L_night, hours
    start_hour: int = MISSING         # the period's first hour of the day (23: 23:00-07:00)
    track: str = MISSING              # shared: the types of a route share its ground track; own
    design: str = MISSING             # rounds: each route alone, then against the others; joint
    rounds: int = MISSING             # design=rounds: rounds in all (1: alone only)
    refine_share: float = MISSING     # a later round's evaluations per route, x optimizer.max_evaluations
    refine_sigma: float = MISSING     # a later round's initial step around the current design
    hsd: HSDCfg = field(default_factory=HSDCfg)
    hsd_tie_break: float = MISSING    # objective=hsd minimises hsd + this x awakenings
    n_above_db: List[float] = MISSING  # N-above thresholds, outdoor L_max, dB(A)
    l_night_levels_db: List[float] = MISSING  # L_night contours (figure, contours.geojson)
    n_above_levels: List[float] = MISSING     # N-above contours: at least this many events


@dataclass
class LimitsCfg:
    """limits: the largest inputs read (:mod:`jaxarrival.limits`); bigger ones are refused in one line."""

    max_input_file_mb: float = 1024.0    # a population CSV, ASCII grid, map or trajectory file, MiB
    max_observers: int = 10_000_000      # observers of a population file (CSV rows, map cells, raster cells)
    max_raster_cells: int = 50_000_000   # rows x columns a raster's header may declare


@dataclass
class ModelConfig:
    """Everything the model needs (shared by the evaluate and optimize entry points)."""

    aircraft: AircraftBaseCfg = field(default_factory=AircraftBaseCfg)  # the kind's schema, when typed
    operation: OperationBaseCfg = field(default_factory=OperationBaseCfg)  # the kind's schema, when typed
    scenario: ScenarioCfg = field(default_factory=ScenarioCfg)
    atmosphere: AtmosphereCfg = field(default_factory=AtmosphereCfg)
    constraints: ConstraintsCfg = field(default_factory=ConstraintsCfg)
    parameterization: ParameterizationCfg = field(default_factory=ParameterizationCfg)
    noise: NoiseCfg = field(default_factory=NoiseCfg)
    dose_response: DoseResponseCfg = field(default_factory=DoseResponseCfg)
    population: PopulationCfg = field(default_factory=PopulationCfg)
    traffic: Optional[str] = None  # a traffic file: a night's movements on route groups (docs/traffic.md)
    objective: str = "hsd"         # what a traffic run minimises: hsd or awakenings (a night objective)
    night: NightCfg = field(default_factory=NightCfg)
    limits: LimitsCfg = field(default_factory=LimitsCfg)


@dataclass
class EvaluateConfig(ModelConfig):
    """``python -m jaxarrival.evaluate`` (conf/evaluate.yaml)."""

    trajectory: Optional[str] = None
    procedure: Optional[str] = None  # an ANP procedural profile (DEFAULT, ICAO_A, ...) instead of a trajectory
    track: Optional[str] = None      # ... along this ground track (a waypoints CSV; None: straight out)
    output: Optional[str] = None
    precision: str = "float64"


@dataclass
class PaperFrameCfg:
    """pbn.paper_frame: where the geographic files draw a procedure of the paper's frame."""

    latitude_deg: float = 0.0       # the threshold, WGS 84 degrees
    longitude_deg: float = 0.0
    course_true_deg: float = 90.0   # the frame's x axis, degrees clockwise from true north


@dataclass
class PBNCfg:
    """pbn: the optimum as a PBN procedure of TF and RF legs (conf/pbn, docs/procedures.md)."""

    enabled: bool = MISSING         # write procedure/ into every optimisation's run directory
    tolerance_nm: float = MISSING   # largest cross-track deviation from the optimum, NM
    max_turns: int = MISSING        # the most RF legs tried
    bank_max_deg: Optional[float] = None  # the RF radius's bank limit; None: the model's
    tailwind_kt: float = MISSING    # wind allowance of the RF radius
    roll_time_s: float = MISSING    # the shortest TF leg, seconds at its ground speed
    max_turn_deg: float = MISSING   # the largest turn at one waypoint
    altitude_window_ft: float = MISSING  # half-width of an intermediate fix's altitude window
    speed_step_kt: float = MISSING  # speed constraints rounded up to this
    vertical: str = MISSING         # flyable, optimum or constraints: the re-flown profile
    name_prefix: str = MISSING      # fix names
    paper_frame: PaperFrameCfg = field(default_factory=PaperFrameCfg)  # the paper frame on a map


@dataclass
class GeoOutputsCfg:
    """geo_outputs: what a runway scenario's run writes in geographic coordinates (conf/config.yaml)."""

    contour_step_m: float = MISSING          # spacing of the grid of observers the contours come from
    sel_levels_db: List[float] = MISSING     # SEL contour levels, outdoor, dB(A)
    lamax_levels_db: List[float] = MISSING   # LAmax contour levels, outdoor, dB(A)
    map_html: bool = True                    # map.html (needs folium: pip install 'jaxarrival[map]')
    figure_view: str = "auto"                # the PNGs: auto (north up on a real runway), geographic, runway


@dataclass
class ParetoCfg:
    """conf/config.yaml ``pareto``: the front of a run with two or three ``objectives``."""

    slots: int = 16                 # restarts side by side (replaces optimizer.restarts in a front run)
    anchor_slots: Dict[str, int] = field(default_factory=lambda: {
        "awakenings": 4, "fuel_kg": 4, "flight_time_s": 1, "hsd": 4})  # slots minimising one objective alone
    evaluations_per_slot: Optional[int] = 20800  # budget: slots x this (null: optimizer's stop rule)
    population_size: Optional[int] = None  # each slot's population (null: optimizer.population_size)
    archive: int = 64               # most non-dominated points kept (and reported)
    chosen_points: int = 4          # points of the front drawn as ground tracks and profiles (3-5)
    scalarisation: str = "chebyshev"  # what the non-anchor slots minimise: chebyshev or epsilon
    reference: Optional[list] = None  # hypervolume reference per objective (null: see README)


@dataclass
class OptimizeConfig(ModelConfig):
    """``python -m jaxarrival.optimize`` (conf/config.yaml)."""

    optimizer: OptimizerCfg = field(default_factory=OptimizerCfg)
    geo_outputs: GeoOutputsCfg = field(default_factory=GeoOutputsCfg)
    pbn: PBNCfg = field(default_factory=PBNCfg)
    objectives: list = field(default_factory=lambda: ["awakenings"])
    pareto: ParetoCfg = field(default_factory=ParetoCfg)
    resume: Optional[str] = None
    figures: bool = True
