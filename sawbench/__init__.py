"""sawbench: repeatable evaluation of humanoid standing-and-walking controllers."""
__version__ = "0.1.0"
