<scene version="3.0.0">
    <!-- A glass sphere (a smooth dielectric) holding a scattering medium, under the small
         area light of room.xml: light refracted into the sphere focuses in the medium
         (volumetric caustics: paths light -> refraction -> medium vertex -> refraction ->
         camera, which next-event estimation cannot reach through the glass). Written for
         Weld's tests after Mitsuba 3's documentation. -->
    <include filename="room.xml"/>

    <shape type="sphere">
        <point name="center" x="0" y="-0.45" z="0"/>
        <float name="radius" value="0.5"/>
        <bsdf type="dielectric">
            <float name="int_ior" value="1.5"/>
            <float name="ext_ior" value="1.0"/>
        </bsdf>
        <medium type="homogeneous" name="interior">
            <float name="sigma_t" value="2.0"/>
            <rgb name="albedo" value="0.95, 0.9, 0.7"/>
            <phase type="hg">
                <float name="g" value="0.3"/>
            </phase>
        </medium>
    </shape>
</scene>
