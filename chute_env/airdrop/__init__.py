"""The whole airdrop, from the aircraft ramp: separation, deployment, snatch, inflation, then the descent
(Heinrich, Noreen & Saari 1973), its canopy catalogue, and the computed air release point that includes them."""
