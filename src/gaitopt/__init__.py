"""gaitopt: walking gaits for small biped robots by approximated optimization, in MuJoCo."""

__version__ = "0.1.0"
