# Test-sized network: every module present, a few channels each. For unit tests only.
preset: tiny
