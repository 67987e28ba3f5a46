"""Online volumetric mapping: static TSDF, dynamic target layer, ESDF snapshots."""
