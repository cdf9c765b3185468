"""Built-in learned-model plugins (structured pH, Hamiltonian network, neural ODE)."""
