"""wheelsim.scenarios: the typed vocabulary of an experiment and its YAML catalogues."""

from scenarios.model import (  # noqa: F401
    CATALOGUE_DIR, ObstacleSpec, RampSpec, Scenario, SensorSpec, StairsSpec, StructureSpec, ViewpointSpec,
    catalogue_path, load_catalogue, scenario_from_dict,
)
