<?xml version="1.0" encoding="UTF-8"?>
<!-- Mainline 120 km/h (33.33 m/s), ramp 80 km/h (22.22 m/s). "entry" is where the mainline
     demand is inserted, anywhere along it (merge.rou.xml); a four-lane entry narrowing to two was
     tried and rejected (the narrowing became a second bottleneck, docs/experiments.md). Lane 0 of
     "merge" is the acceleration lane fed by the ramp; it has no successor (a lane drop at
     merge_end). -->
<edges>
    <edge id="entry" from="start" to="narrow" numLanes="2" speed="33.33"/>
    <edge id="up" from="narrow" to="merge_start" numLanes="2" speed="33.33"/>
    <edge id="ramp" from="ramp_start" to="merge_start" numLanes="1" speed="22.22"/>
    <edge id="merge" from="merge_start" to="merge_end" numLanes="3" speed="33.33"/>
    <edge id="down" from="merge_end" to="end" numLanes="2" speed="33.33"/>
</edges>
