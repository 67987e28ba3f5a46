"""The Robot interface that the simulator (telekit.sim) and the Spot backend implement."""
