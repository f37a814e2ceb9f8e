<scene version="3.0.0">
    <!-- Anisotropic roughconductor and roughdielectric (alpha_u != alpha_v) under an area
         light: a brushed-gold floor (a rectangle: its tangent dp/du is the world x axis), a
         Beckmann sphere brushed along its parallels and a rough glass sphere. Written for
         Weld's tests: tests/bsdf_plugins.rs (pt, bpt and vcm agree, 32 x 32) and
         tests/anisotropic_mitsuba.rs (against Mitsuba 3's reference, 64 x 64). -->
    <default name="spp" value="16"/>
    <integrator type="path"><integer name="max_depth" value="6"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world"><lookat origin="0, 1.4, 4" target="0, 0.5, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="64"/><rfilter type="box"/></film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/></transform>
        <bsdf type="roughconductor">
            <string name="distribution" value="ggx"/>
            <float name="alpha_u" value="0.05"/><float name="alpha_v" value="0.3"/>
            <rgb name="eta" value="0.143036, 0.375307, 1.44205"/>
            <rgb name="k" value="3.983, 2.38556, 1.60336"/>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><translate value="0, 0, -1.5"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.3, 0.5, 0.7"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="0.6"/><rotate x="1" angle="60"/><translate value="0, 2.2, -0.8"/></transform>
        <emitter type="area"><rgb name="radiance" value="12, 11, 10"/></emitter>
    </shape>
    <shape type="sphere">
        <point name="center" value="-0.6, 0.5, 0.2"/><float name="radius" value="0.5"/>
        <bsdf type="roughconductor">
            <string name="distribution" value="beckmann"/>
            <float name="alpha_u" value="0.4"/><float name="alpha_v" value="0.04"/>
            <rgb name="eta" value="1.65746, 0.880369, 0.521229"/>
            <rgb name="k" value="9.22387, 6.26952, 4.837"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" value="0.7, 0.45, 0.5"/><float name="radius" value="0.45"/>
        <bsdf type="roughdielectric">
            <string name="distribution" value="ggx"/>
            <float name="alpha_u" value="0.05"/><float name="alpha_v" value="0.35"/>
            <float name="int_ior" value="1.5"/><float name="ext_ior" value="1"/>
        </bsdf>
    </shape>
</scene>
