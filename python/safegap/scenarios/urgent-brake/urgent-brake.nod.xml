<?xml version="1.0" encoding="UTF-8"?>
<!-- A urgent-brake single-lane road of 6 km. Regenerate the network with:
     netconvert -n urgent-brake.nod.xml -e urgent-brake.edg.xml -o urgent-brake.net.xml -->
<nodes>
    <node id="start" x="0.0" y="0.0" type="priority"/>
    <node id="end" x="6000.0" y="0.0" type="priority"/>
</nodes>
