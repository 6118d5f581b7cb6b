"""The peer laws flown beside the paper's (PX4's cascade, Lee's SO(3) law), pure. Imports
``controller.law`` and ``controller.peers`` only."""
