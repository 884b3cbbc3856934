"""Controllers for RoadRide-v0: passive dampers and the classical semi-active laws."""
