"""Built-in controller plugins (optimal EB-PBC, PD+, standard EB-PBC, neural policy)."""
