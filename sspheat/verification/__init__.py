"""What results are checked against: problems with exact or manufactured solutions, error norms, error quadrature and export."""
