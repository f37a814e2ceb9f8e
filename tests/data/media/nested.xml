<scene version="3.0.0">
    <!-- Nested media: a glass ball (dielectric, index 1.5, slightly absorbing glass)
         holding a liquid ball (index 1.33 inside the glass, a scattering medium), in the
         room of room.xml. The inner surface separates the glass's medium (exterior) from
         the liquid (interior), with ext_ior the glass's index; the outer one the glass's
         medium from vacuum. Beside it, a null box of thin fog touches nothing. Written
         for Weld's tests after Mitsuba 3's documentation. -->
    <include filename="room.xml"/>

    <medium type="homogeneous" id="glass_medium">
        <rgb name="sigma_t" value="0.1, 0.05, 0.1"/>
        <float name="albedo" value="0"/>
    </medium>
    <medium type="homogeneous" id="liquid">
        <!-- extinction (0.6, 1.5, 3.0): an rgb in [0, 1] times scale, which Mitsuba 3 and
             Weld read alike (Mitsuba's RGB variants read a <spectrum> sigma_t as a
             reflectance: D65-weighted and clamped to [0, 1]) -->
        <rgb name="sigma_t" value="0.2, 0.5, 1.0"/>
        <float name="scale" value="3"/>
        <rgb name="albedo" value="0.9, 0.8, 0.6"/>
        <phase type="hg"/>
    </medium>

    <shape type="sphere">
        <point name="center" x="-0.3" y="-0.5" z="0"/>
        <float name="radius" value="0.45"/>
        <bsdf type="dielectric"><float name="int_ior" value="1.5"/><float name="ext_ior" value="1.0"/></bsdf>
        <ref name="interior" id="glass_medium"/>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.3" y="-0.5" z="0"/>
        <float name="radius" value="0.38"/>
        <bsdf type="dielectric"><float name="int_ior" value="1.33"/><float name="ext_ior" value="1.5"/></bsdf>
        <ref name="interior" id="liquid"/>
        <ref name="exterior" id="glass_medium"/>
    </shape>

    <shape type="cube">
        <transform name="to_world"><scale value="0.25"/><translate x="0.55" y="-0.7" z="0.2"/></transform>
        <bsdf type="null"/>
        <medium type="homogeneous" name="interior">
            <float name="sigma_t" value="0.8"/>
            <float name="albedo" value="0.95"/>
        </medium>
    </shape>
</scene>
