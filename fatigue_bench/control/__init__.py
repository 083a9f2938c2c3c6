"""Controllers: position and force tracking laws, estimators, the hybrid supervisor."""
