<scene version="3.0.0">
    <!-- A box of homogeneous fog behind an invisible (null) boundary, standing on the
         floor of the room of room.xml, lit by its area light. Written for Weld's tests
         after Mitsuba 3's documentation (homogeneous medium, null BSDF, volpath). -->
    <include filename="room.xml"/>

    <medium type="homogeneous" id="fog">
        <rgb name="sigma_t" value="0.6, 0.8, 1.0"/>
        <float name="albedo" value="0.8"/>
        <float name="scale" value="2.5"/>
        <boolean name="sample_emitters" value="true"/>
        <phase type="isotropic"/>
    </medium>

    <shape type="cube">
        <transform name="to_world"><scale value="0.45"/><translate x="0.1" y="-0.54" z="0"/></transform>
        <bsdf type="null"/>
        <ref name="interior" id="fog"/>
    </shape>
</scene>
