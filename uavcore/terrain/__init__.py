"""Terrain generation (McClure's algorithm)."""

from uavcore.terrain.mcclure import MESH_BOXES, TerrainCloud, TerrainMethod, generate_terrain, grow_cloud, mesh_cloud

__all__ = ["MESH_BOXES", "TerrainCloud", "TerrainMethod", "generate_terrain", "grow_cloud", "mesh_cloud"]
