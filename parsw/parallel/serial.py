"""A stand-in for mpi4py's MPI module where mpi4py is not installed: one process, a 1-rank
communicator with the interface parsw uses (the same code path as `mpirun -n 1`). Reductions
return their argument, gathers a one-element list, point-to-point calls are never made (a
single strip has no neighbours)."""
import os

import numpy as np

SUM, MIN, MAX, LOR = "sum", "min", "max", "lor"
COMM_TYPE_SHARED = 0


class Request:
    @staticmethod
    def Waitall(requests):
        return None


class SerialComm:
    """The communicator of a single process."""
    rank = 0
    size = 1

    def Get_rank(self):
        return 0

    def Get_size(self):
        return 1

    def Dup(self):
        return SerialComm()

    def Split_type(self, *args, **kwargs):
        return SerialComm()

    def Barrier(self):
        return None

    def allreduce(self, value, op=SUM):
        return value

    def Allreduce(self, send, recv, op=SUM):
        np.copyto(recv, send)

    def allgather(self, value):
        return [value]

    def gather(self, value, root=0):
        return [value]

    def bcast(self, value, root=0):
        return value

    def exscan(self, value, op=SUM):
        return None                     # as MPI: undefined on rank 0

    def alltoall(self, values):
        return list(values)

    def Abort(self, code=1):
        os._exit(code)

    def Isend(self, *args, **kwargs):
        raise RuntimeError("a 1-rank run has no neighbour to send to")

    Irecv = Isend


COMM_WORLD = SerialComm()
COMM_SELF = SerialComm()
