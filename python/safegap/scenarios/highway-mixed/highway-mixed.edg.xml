<?xml version="1.0" encoding="UTF-8"?>
<edges>
    <edge id="e0" from="west" to="a" numLanes="3" speed="33.33"/>
    <edge id="e1" from="a" to="b" numLanes="3" speed="33.33"/>
    <edge id="e2" from="b" to="east" numLanes="3" speed="33.33"/>
</edges>
