"""The campaign: the runner and its bench contract, the cycle loop, acceptance, sessions."""
