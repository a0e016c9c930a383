"""Domain decomposition in strips along x: pure strip arithmetic, the ghost plan, and the Domain
(MPI communicator, migration, global reductions). All MPI lives in this package."""
