"""The one pick pipeline: the candidate every stage passes on, the stage protocols, the pick loop that
owns the avoid list, the limits and the stop decision, its records, observers, and the onboarding cache."""
