"""Rigs shared by the dynamics tests (plain data, built with the validating constructor)."""

from ddfs.science.rig import RigParameters

BASE = dict(m_y1=7.53, m_y2=7.61, m_s=510.0, J_gz=78.0, J_gx=51.0, k_e1=3.0e7, k_e2=2.5e7,
            k_bx=3.0e8, k_bz=2.0e8, L=0.8, a=0.45)


def rig(**changes) -> RigParameters:
    data = dict(BASE)
    data.update(changes)
    return RigParameters.from_dict(data)
