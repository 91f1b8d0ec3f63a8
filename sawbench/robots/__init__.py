"""Robot profiles and models shipped with sawbench."""
