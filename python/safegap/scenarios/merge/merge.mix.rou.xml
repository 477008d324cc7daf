<?xml version="1.0" encoding="UTF-8"?>
<!-- The traffic mix: each departing vehicle draws its vType from this distribution (SUMO's
     random stream, seeded by the seed option). safegap's bottleneck experiment writes this file per run
     with the share p of connected vehicles (safegap.bottleneck.mix_routes); this copy is
     p = 0.25 of "cav", for running the scenario by hand or with safegap attach with vtype cav. -->
<routes>
    <vTypeDistribution id="traffic" vTypes="human cav" probabilities="0.75 0.25"/>
</routes>
