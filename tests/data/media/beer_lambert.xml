<scene version="3.0.0">
    <!-- Beer-Lambert: an orthographic camera looks along -z at an emitting plane of
         radiance 1 through a slab of purely absorbing medium (albedo 0) 0.5 thick,
         behind a null boundary. The left half of the image sees the plane through the
         slab: radiance exp(-sigma_t * 0.5) = (0.7788, 0.6065, 0.3679) per channel; the
         right half sees it directly: 1. Written for Weld's tests after Mitsuba 3's
         documentation. -->
    <default name="spp" value="16"/>
    <default name="res" value="32"/>

    <integrator type="volpath">
        <integer name="max_depth" value="4"/>
    </integrator>
    <sensor type="orthographic">
        <transform name="to_world"><scale value="1"/><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <medium type="homogeneous" id="absorber">
        <rgb name="sigma_t" value="0.25, 0.5, 1.0"/>
        <float name="albedo" value="0"/>
        <float name="scale" value="2"/>
    </medium>

    <!-- the slab: x in [-2, 0], |y| <= 2, z in [0.75, 1.25] -->
    <shape type="cube">
        <transform name="to_world"><scale x="1" y="2" z="0.25"/><translate x="-1" y="0" z="1"/></transform>
        <bsdf type="null"/>
        <ref name="interior" id="absorber"/>
    </shape>

    <!-- the emitting plane at z = 0, facing +z -->
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter>
    </shape>
</scene>
