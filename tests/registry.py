"""Small settings of every registered env id, shared by the tests that run each of them."""

SMALL = {
    "logmppi_gym/CartPoleSwingUp-v0": {},
    "logmppi_gym/ClutteredNav-v0": {"world_size": 10.0, "obstacle_spacing": 3.0},
    "logmppi_gym/ForestNav-v0": {"route": "forest2"},
    "logmppi_gym/IndoorNav-v0": {},
    "logmppi_gym/PedestrianCorridor-v0": {},
    "logmppi_gym/BARN-v0": {"world": 0},
}
