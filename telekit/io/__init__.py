"""Reading and writing RGB-D recordings (TUM layout + camera.json)."""
