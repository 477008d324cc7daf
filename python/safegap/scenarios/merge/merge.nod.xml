<?xml version="1.0" encoding="UTF-8"?>
<!-- A two-lane freeway with an on-ramp merge: a 1 km entry edge (where the mainline demand is
     inserted), 1 km more to the merge; the ramp joins a 326 m acceleration lane (edge "merge",
     three lanes) that ends at merge_end, where the freeway is two lanes again. Regenerate the
     network: netconvert -c merge.netccfg -->
<nodes>
    <node id="start" x="0" y="0"/>
    <node id="narrow" x="1000" y="0"/>
    <node id="merge_start" x="2000" y="0"/>
    <node id="merge_end" x="2326" y="0"/>
    <node id="end" x="3126" y="0"/>
    <node id="ramp_start" x="1700" y="-60"/>
</nodes>
