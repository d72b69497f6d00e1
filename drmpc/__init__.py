"""drmpc package."""
