"""Terrain generation (McClure's algorithm)."""

from uavcore.terrain.mcclure import TerrainCloud, generate_terrain, grow_cloud, mesh_cloud

__all__ = ["TerrainCloud", "generate_terrain", "grow_cloud", "mesh_cloud"]
