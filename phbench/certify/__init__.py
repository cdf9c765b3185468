"""Stability certificates: the quantities of the paper's Lemmas 1-3 and Theorem 1 computed
for a trained passivity-based controller, on its design model and on the true plant, and
checked against its test episodes (``certify``)."""

from phbench.certify.certificate import COLUMNS, CertifySettings, certify
from phbench.certify.domain import DomainSettings

__all__ = ["COLUMNS", "CertifySettings", "DomainSettings", "certify"]
