"""The Hydra configs, installed as the package ``gandi_conf`` (see pyproject.toml).

Hydra loads them with ``config_path="pkg://gandi_conf"``, and its pkg:// source accepts a
package only if this file exists; it holds no code."""
