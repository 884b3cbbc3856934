"""The RoadRide-v0 Gymnasium environment, its batched core and vector adapters."""
