# Reduced plant of the FEM stack (written by inertial-slider fem; regenerate with make plant)
modes:
- frequency_hz: 275482.3408244296
  damping_ratio: 0.02
  contact_gain: -0.9162428786542176
  voltage_gain: 0.745991925898187
- frequency_hz: 317472.31924901035
  damping_ratio: 0.02
  contact_gain: -41.29846193832209
  voltage_gain: -13.132621758691819
- frequency_hz: 333487.68787207693
  damping_ratio: 0.02
  contact_gain: 59.38662826998892
  voltage_gain: 21.031938895064357
- frequency_hz: 373008.9083264817
  damping_ratio: 0.02
  contact_gain: 2.1622808835852667
  voltage_gain: 0.9566805736002141
- frequency_hz: 390772.027422717
  damping_ratio: 0.02
  contact_gain: -38.571913143202714
  voltage_gain: -6.99134700080335
- frequency_hz: 411868.4454990174
  damping_ratio: 0.02
  contact_gain: -36.59320406618833
  voltage_gain: -6.059350848364406
- frequency_hz: 450354.0470904558
  damping_ratio: 0.02
  contact_gain: 10.798640488380558
  voltage_gain: 3.8827240272476082
- frequency_hz: 506593.93418972794
  damping_ratio: 0.02
  contact_gain: 14.910251823190052
  voltage_gain: 2.063817870225731
- frequency_hz: 519268.1392030562
  damping_ratio: 0.02
  contact_gain: -19.094621467245698
  voltage_gain: 1.4949974258228524
- frequency_hz: 557918.1472980134
  damping_ratio: 0.02
  contact_gain: -1.8217489710352872
  voltage_gain: 0.30301968455990025
- frequency_hz: 588714.1878162221
  damping_ratio: 0.02
  contact_gain: 2.500948770006181
  voltage_gain: 1.0753690945596233
- frequency_hz: 635847.2976058425
  damping_ratio: 0.02
  contact_gain: 37.738799176956185
  voltage_gain: 3.8464321795217367
- frequency_hz: 644301.0308161216
  damping_ratio: 0.02
  contact_gain: -5.784386437583336
  voltage_gain: -0.5960430940974262
- frequency_hz: 662746.895616825
  damping_ratio: 0.02
  contact_gain: -5.9058098763640805
  voltage_gain: -0.39539754815178846
- frequency_hz: 681485.8817691191
  damping_ratio: 0.02
  contact_gain: -43.11689179020294
  voltage_gain: -9.29534512704489
- frequency_hz: 691814.4450761331
  damping_ratio: 0.02
  contact_gain: 14.382918707824931
  voltage_gain: 1.7817249043917303
- frequency_hz: 698665.3540974482
  damping_ratio: 0.02
  contact_gain: 21.365641001336556
  voltage_gain: 1.5994291052020235
- frequency_hz: 707172.8571779515
  damping_ratio: 0.02
  contact_gain: -6.171240093852925
  voltage_gain: -2.1196787843503127
- frequency_hz: 749093.9620256528
  damping_ratio: 0.02
  contact_gain: -1.8929649886398692
  voltage_gain: 0.8708845265140185
- frequency_hz: 758475.2386533244
  damping_ratio: 0.02
  contact_gain: 43.532814101332924
  voltage_gain: 6.315915493091598
- frequency_hz: 761704.2077321991
  damping_ratio: 0.02
  contact_gain: 53.88927512880374
  voltage_gain: 5.984985063645846
- frequency_hz: 775496.9541869442
  damping_ratio: 0.02
  contact_gain: -20.0200166714447
  voltage_gain: -4.473506898125839
- frequency_hz: 787856.9477572471
  damping_ratio: 0.02
  contact_gain: 73.50037400472685
  voltage_gain: -3.287379216580134
- frequency_hz: 813054.2417080763
  damping_ratio: 0.02
  contact_gain: -4.500610691118119
  voltage_gain: -0.7588257704567964
- frequency_hz: 819881.0850967115
  damping_ratio: 0.02
  contact_gain: -36.01068950545067
  voltage_gain: 1.1113092022743087
- frequency_hz: 836875.0500885602
  damping_ratio: 0.02
  contact_gain: 1.7105701150269574
  voltage_gain: -0.35773515671487
- frequency_hz: 844380.3562644173
  damping_ratio: 0.02
  contact_gain: 9.928681643120406
  voltage_gain: -0.14097220438176647
residual:
  voltage: 2.5803232720596383e-11
  force: 3.444272586147527e-08
provenance:
  mesh: stack, paper mesh
  elements: 6750
  source: Cu-Be/PZT-5A/Cu-Be stack, bottom fixed, short-circuit modes, contact = mean
    of the two ball contacts
  created_by: inertial-slider fem --mesh paper --modes 60
  free_stroke_m_per_V: 5.83987975180431e-10
