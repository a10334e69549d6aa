"""Example tasks built on `envs` from outside the package (each module registers itself when imported)."""
