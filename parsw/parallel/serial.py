"""A stand-in for mpi4py's MPI module where mpi4py is not installed: one process, a 1-rank
communicator with the interface parsw uses (the same code path as `mpirun -n 1`). Reductions
return their argument (the buffer forms copy it into the receive buffer), gathers a one-element
list, broadcasts leave the buffer as it is, point-to-point calls are never made (a single strip
has no neighbours). tests/unit/test_install.py checks that every communicator method parsw's
source calls is here."""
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

    def Bcast(self, buf, root=0):
        return None                     # the root's buffer is everyone's

    def reduce(self, value, op=SUM, root=0):
        return value

    def Reduce(self, send, recv, op=SUM, root=0):
        np.copyto(recv, send)

    def Allgather(self, send, recv):
        np.copyto(np.reshape(recv, np.shape(send)), send)

    def scatter(self, values, root=0):
        return values[0]

    def scan(self, value, op=SUM):
        return value

    def exscan(self, value, op=SUM):
        return None                     # as MPI: undefined on rank 0

    def alltoall(self, values):
        return list(values)

    def Abort(self, code=1):
        os._exit(code)

    def Isend(self, *args, **kwargs):
        raise RuntimeError("a 1-rank run has no neighbour to send to")

    Irecv = Send = Recv = Sendrecv = Isend


COMM_WORLD = SerialComm()
COMM_SELF = SerialComm()
