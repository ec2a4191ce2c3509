task:
  scenario: formation
  formation: [2.0, 0.5]
  w_C: 1.0
