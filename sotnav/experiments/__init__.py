"""End-to-end experiments built from the sotnav packages (walk, closed loop, the paper's demo)."""
